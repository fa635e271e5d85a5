"""Many runs: initial states drawn from the initial set, input draws, one summary row per run.

Run i draws its initial state with the generator seeded by (seed, i) and its random inputs
with seeds derived from the same pair, so any row can be replayed alone (`run_one`).
Runs are spread over worker processes (fork, so the compiled model is shared, not pickled);
each worker simulates its chunk vectorised (run_vectorised: the flows of runs in the same
location are advanced together) or, with vectorise=False, one run after the other.
"""

from __future__ import annotations

import io
import math
import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from hybridc import diagnostics as D
from hybridc.backends.sim.engine import IvpFlow
from hybridc.backends.sim.initial import initial_state
from hybridc.backends.sim.inputs import make_plan
from hybridc.backends.sim.model import SimModel
from hybridc.backends.sim.runner import Run, Settings, flow_of
from hybridc.backends.sim.summary import summarize

COLUMNS = ("run", "status", "collision", "collision_time", "min_gap", "min_gap_time", "min_ttc", "max_deceleration",
           "mean_abs_jerk", "jumps", "safety_entries", "time_in_safety", "min_forbidden_margin", "end_time")

CHUNKS = 16      # a batch is cut into this many chunks (each one vectorised), spread over the workers,
MAX_CHUNK = 500  # of at most this many runs (the runs of a chunk are in memory together)
_JOB: dict = {}  # the job a forked worker runs (set before the pool starts)


def _start(sm: SimModel, i: int, seed: int, init: dict, specs: dict, settings: dict, default: str | None):
    """Run i's row and its Run with initial state, or None when the start fails (the row says why)."""
    rng = np.random.default_rng([seed, i])
    run_seed = int(rng.integers(2**31))
    cfg = Settings(seed=run_seed, **settings)
    plan = make_plan(sm, specs, cfg.horizon, run_seed, default)
    row: dict = {"run": i}
    try:
        z0, loc0 = initial_state(sm, init, plan.values(0.0), rng)
        cfg.check()
    except D.DiagnosticError as exc:
        row.update(status="error", error=exc.diagnostics[0].message)
        return row, None
    return row, (Run(sm, plan, cfg), z0, loc0)


def _fill(sm: SimModel, row: dict, trace, z0: np.ndarray) -> dict:
    s = summarize(trace, sm)
    row.update({k: s.get(k) for k in COLUMNS if k != "run"})
    row.update({f"init_{x}": float(z0[sm.index[x]]) for x in sm.states})
    return row


def run_one(sm: SimModel, i: int, seed: int, init: dict, specs: dict, settings: dict, default: str | None) -> dict:
    row, started = _start(sm, i, seed, init, specs, settings, default)
    if started is None:
        return row
    r, z0, loc0 = started
    try:
        trace = r.go(z0, loc0)
    except D.DiagnosticError as exc:
        row.update(status="error", error=exc.diagnostics[0].message)
        return row
    return _fill(sm, row, trace, z0)


_ERRORS = (ZeroDivisionError, OverflowError, ValueError, FloatingPointError)


def run_vectorised(sm: SimModel, indices, seed: int, init: dict, specs: dict, settings: dict,
                   default: str | None) -> list[dict]:
    """Runs `indices` together, with the same rows as run_one (to rounding).

    Every run is a generator (Run.steps) that stops at each stretch of exact flow; in each round,
    the pending flows of runs in the same location with the same watches (same flow, same stack)
    are advanced by one AffineFlow.advance_many, and each run then makes its own decisions (jumps,
    inputs, projections) up to its next flow.  So runs are vectorised while their location
    sequences agree and split into groups as they diverge; a run alone in its group flows alone.
    """
    rows: dict[int, dict] = {}
    live: dict[int, tuple] = {}      # i -> (generator, z0, run)
    pending: dict[int, object] = {}  # i -> FlowRequest

    def send(i: int, value) -> None:
        gen, z0, r = live[i]
        try:
            req = next(gen) if value is None else gen.send(value)
        except StopIteration as stop:
            del live[i]
            _fill(sm, rows[i], stop.value, z0)
        except D.DiagnosticError as exc:
            del live[i]
            rows[i].update(status="error", error=exc.diagnostics[0].message)
        else:
            pending[i] = req

    for i in indices:
        row, started = _start(sm, i, seed, init, specs, settings, default)
        rows[i] = row
        if started is not None:
            r, z0, loc0 = started
            live[i] = (r.steps(z0, loc0), z0, r)
            send(i, None)
    while pending:
        groups: dict[tuple, list[int]] = {}
        for i, req in pending.items():
            groups.setdefault((id(req.flow), id(req.stacked)), []).append(i)
        for ids in groups.values():
            reqs = [pending.pop(i) for i in ids]
            q, grid = reqs[0], live[ids[0]][2].grid
            results: list = []
            if len(reqs) > 1 and q.stacked is not None:
                try:
                    results = q.flow.advance_many([(r.t, r.z, r.t_stop, r.theta) for r in reqs], q.watches, grid,
                                                  q.stacked)
                except _ERRORS:
                    results = []  # find out which run raised: one by one
            if not results:
                for r in reqs:
                    try:
                        results.append(r.flow.advance(r.t, r.z, r.t_stop, r.watches, grid, r.stacked, r.theta))
                    except _ERRORS as exc:
                        results.append(exc)
            for i, res in zip(ids, results, strict=True):
                send(i, res)
    return [rows[i] for i in indices]


def _chunk(bounds: tuple[int, int]) -> list[dict]:
    j = _JOB
    args = (j["seed"], j["init"], j["specs"], j["settings"], j["default"])
    if j["vectorise"]:
        return run_vectorised(j["sm"], list(range(*bounds)), *args)
    return [run_one(j["sm"], i, *args) for i in range(*bounds)]


def run_batch(sm: SimModel, n: int, seed: int, init: dict | None = None, specs: dict | None = None,
              settings: dict | None = None, jobs: int | None = None, default: str | None = "random",
              vectorise: bool = True) -> list[dict]:
    """n runs; `settings` are Settings fields except seed (horizon is required).  `vectorise`:
    advance the flows of runs in the same location together (run_vectorised), else one by one."""
    settings = dict(settings or {})
    settings.setdefault("dense", True)
    Settings(seed=0, **settings).check()
    init, specs = dict(init or {}), dict(specs or {})
    # Check the specifications and the given initial values once, before forking.
    plan = make_plan(sm, specs, settings["horizon"], seed, default)
    initial_state(sm, init, plan.values(0.0), np.random.default_rng(0))
    jobs = jobs or min(2, os.cpu_count() or 1)
    _warm(sm, settings)
    _JOB.update(sm=sm, seed=seed, init=init, specs=specs, settings=settings, default=default, vectorise=vectorise)
    # chunks depend on n only, not on jobs: a vectorised chunk's rounding depends on which runs
    # flow together, so this keeps the rows identical whatever the number of workers
    step = max(1, min(math.ceil(n / CHUNKS), MAX_CHUNK))
    chunks = [(a, min(n, a + step)) for a in range(0, n, step)]
    if jobs <= 1 or n < 8 or "fork" not in mp.get_all_start_methods():
        rows = [r for c in chunks for r in _chunk(c)]
    else:
        with ProcessPoolExecutor(jobs, mp_context=mp.get_context("fork")) as pool:
            rows = [r for part in pool.map(_chunk, chunks) for r in part]
    _JOB.clear()
    return rows


def _warm(sm: SimModel, settings: dict) -> None:
    """Load and build, before forking, what every worker would otherwise load or build for itself
    (about 0.15 s of CPU each): scipy's root finder (the summary's) and integrator, and the flow of
    every location (its matrix exponential)."""
    import scipy.optimize  # noqa: F401

    cfg = Settings(seed=0, **settings)
    for L in sm.locations:
        try:
            flow = flow_of(sm, L, cfg)
        except D.DiagnosticError:
            continue  # the runs report it
        if isinstance(flow, IvpFlow):
            import scipy.integrate  # noqa: F401


def to_csv(rows: list[dict]) -> str:
    extra = sorted({k for r in rows for k in r} - set(COLUMNS))
    header = list(COLUMNS) + extra
    out = io.StringIO()
    out.write(",".join(header) + "\n")
    for r in rows:
        out.write(",".join(_cell(r.get(k)) for k in header) + "\n")
    return out.getvalue()


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    s = str(v)
    return '"' + s.replace('"', '""') + '"' if any(c in s for c in ',"\n') else s


def aggregate(rows: list[dict]) -> dict:
    ok = [r for r in rows if r.get("status") != "error"]
    gaps = [r["min_gap"] for r in ok if r.get("min_gap") is not None]
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r.get("status", "?")] = statuses.get(r.get("status", "?"), 0) + 1
    out = {"runs": len(rows), "statuses": statuses, "collisions": sum(1 for r in ok if r.get("collision"))}
    if gaps:
        k = int(np.argmin(gaps))
        out["min_gap"] = gaps[k]
        out["min_gap_run"] = [r for r in ok if r.get("min_gap") is not None][k]["run"]
    return out
