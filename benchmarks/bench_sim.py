"""Simulator benchmarks: medians, and the ratio against solve_ivp with events on the same runs.

    python benchmarks/bench_sim.py              # everything, with a 10,000-run batch on 2 cores
    python benchmarks/bench_sim.py --runs 1000  # a smaller batch

Reported (the issue's targets in brackets):
1. one 60 s highway run of S-MOHA + HIT (< 20 ms), for three leader inputs; exact vs solve_ivp
   (DOP853, rtol 1e-10, atol 1e-12) on the same run, the ratio (>= 20x), and how far apart they are
   (max relative state difference on the output grid, max event-time difference); the same for
   two event-heavy models (PD + HIT, M-MOHA + BD: tens of jumps per run);
2. accuracy against a closed form (the Helly law behind a constant-speed leader): both errors
   (the accuracy measure: max |gap error| in m over 600 s);
3. a batch of N runs from the initial set with random leader inputs on 2 worker processes
   (10,000 in < 60 s): vectorised (the default), one by one (the first 2,000 runs, extrapolated),
   and solve_ivp (the first 200, extrapolated).
Timings are CPU medians of repeated runs in this process, the two integrators' repetitions
interleaved (the batch: wall clock).  BLAS threads compete with the worker processes, so set
OPENBLAS_NUM_THREADS=1 (done below, before numpy loads).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from hybridc.api import loads  # noqa: E402
from hybridc.backends.sim import prepare, simulate  # noqa: E402
from hybridc.backends.sim.batch import run_batch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "acc" / "highway_smoha_hit.ha"


def cpu_median(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return statistics.median(times), out


def side_by_side(fa, fb, repeat_a: int, repeat_b: int) -> tuple[tuple[float, object], tuple[float, object]]:
    """CPU medians of two functions, their repetitions interleaved (b after every few a's), so
    that a change in the machine's load affects both alike."""
    ta, tb, out_a, out_b = [], [], None, None
    every = max(1, repeat_a // repeat_b)
    for i in range(max(repeat_a, repeat_b * every)):
        if i < repeat_a:
            t0 = time.process_time()
            out_a = fa()
            ta.append(time.process_time() - t0)
        if i % every == 0 and len(tb) < repeat_b:
            t0 = time.process_time()
            out_b = fb()
            tb.append(time.process_time() - t0)
    return (statistics.median(ta), out_a), (statistics.median(tb), out_b)


def max_rel_diff(a, b) -> float:
    ga, gb = a.grid_rows(), b.grid_rows()
    n = min(len(ga), len(gb))
    va, vb = a.values[ga[:n]], b.values[gb[:n]]
    return float(np.max(np.abs(va - vb) / np.maximum(1.0, np.abs(vb))))


EVENT_HEAVY = ("acc/highway_pd_hit.ha", "moha/m_moha_bd.ha")  # tens of jumps per 60 s run


def single_runs(sm, repeat: int, label: str = MODEL.name) -> None:
    print(f"1. one 60 s run of {label} (CPU median of {repeat}; solve_ivp: of {max(3, repeat // 5)})")
    print(f"   {'leader input':<22}{'exact':>10}{'solve_ivp':>12}{'ratio':>8}{'jumps':>7}{'max rel diff':>14}"
          f"{'event dt':>10}")
    for spec in (None, "brake:at=5", "random:seed=3,dwell=2"):
        inputs = {"a_l": spec} if spec else None
        (te, a), (ti, b) = side_by_side(lambda inputs=inputs: simulate(sm, horizon=60, inputs=inputs),
                                        lambda inputs=inputs: simulate(sm, horizon=60, inputs=inputs,
                                                                       integrator="ivp"),
                                        repeat, max(3, repeat // 5))
        dt = max((abs(x.time - y.time) for x, y in zip(a.events, b.events, strict=True)), default=0.0)
        same = [e.name for e in a.events] == [e.name for e in b.events]
        print(f"   {spec or 'default (a_l = 0)':<22}{te * 1e3:>8.2f}ms{ti * 1e3:>10.2f}ms{ti / te:>7.1f}x"
              f"{len(a.jumps):>7}{max_rel_diff(a, b):>14.1e}{dt if same else math.nan:>10.1e}")


HELLY = """
param C1 = 0.0425
param C2 = 0.0051
param alpha = 22.37
automaton leader { var x_l  var v_l  location road initial { flow x_l' = v_l } }
automaton follower {
  var x_f
  var v_f
  location follow initial { flow x_f' = v_f, v_f' = C1 * (v_l - v_f) + C2 * (x_l - x_f - (alpha + v_f)) }
}
system acc = leader || follower
initial: x_l == 150 & x_f == 0 & v_l == 22 & v_f == 33
"""


def accuracy(repeat: int) -> None:
    C1, C2, alpha, v_l = 0.0425, 0.0051, 22.37, 22.0
    s = -(C1 + C2) / 2
    w = math.sqrt(C2 - s * s)
    e0, de0 = 150 - (alpha + v_l), v_l - 33.0
    sm = prepare(loads(HELLY, "helly.ha"))
    print("2. accuracy against the closed form (Helly law, constant leader, 600 s, max |gap error|)")
    for integ in ("exact", "ivp"):
        t, tr = cpu_median(lambda integ=integ: simulate(sm, horizon=600, dt=1.0, integrator=integ), repeat)
        gap = alpha + v_l + np.exp(s * tr.times) * (e0 * np.cos(w * tr.times) + (de0 - s * e0) / w
                                                    * np.sin(w * tr.times))
        err = float(np.max(np.abs(tr["x_l"] - tr["x_f"] - gap)))
        print(f"   {integ:<10} error {err:.2e} m   CPU {t * 1e3:.2f} ms")


def batch(sm, runs: int, jobs: int) -> None:
    print(f"3. batch: {runs} runs of 60 s, initial states drawn from the set, random leader inputs, {jobs} workers")
    settings = {"horizon": 60.0}
    t0 = time.perf_counter()
    rows = run_batch(sm, runs, 1, settings=settings, jobs=jobs)
    wall = time.perf_counter() - t0
    n_one = min(2000, runs)
    t1 = time.perf_counter()
    one = run_batch(sm, n_one, 1, settings=settings, jobs=jobs, vectorise=False)
    wall_one = (time.perf_counter() - t1) * runs / n_one
    n_ivp = min(200, runs)
    t2 = time.perf_counter()
    ref = run_batch(sm, n_ivp, 1, settings=dict(settings, integrator="ivp"), jobs=jobs)
    wall_ivp = (time.perf_counter() - t2) * runs / n_ivp
    gaps = np.array([r["min_gap"] for r in rows[:n_ivp]])
    gaps_ivp = np.array([r["min_gap"] for r in ref])
    same = all(a["jumps"] == b["jumps"] and a["status"] == b["status"] for a, b in zip(rows, one, strict=False))
    diff_one = max(abs(a["min_gap"] - b["min_gap"]) for a, b in zip(rows, one, strict=False))
    print(f"   vectorised {wall:8.2f} s wall ({wall / runs * 1e3 * jobs:.2f} ms CPU per run); "
          f"collisions: {sum(bool(r.get('collision')) for r in rows)}; "
          f"statuses: {sorted({r['status'] for r in rows})}")
    print(f"   one by one {wall_one:8.2f} s wall, extrapolated from {n_one} runs; vectorised is {wall_one / wall:.2f}x "
          f"faster; same statuses and jumps: {same}; max |min_gap difference| {diff_one:.1e} m")
    print(f"   solve_ivp  {wall_ivp:8.2f} s wall, extrapolated from {n_ivp} runs; ratio {wall_ivp / wall:.1f}x; "
          f"max |min_gap difference| {np.max(np.abs(gaps - gaps_ivp)):.1e} m")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10_000, help="batch size (default 10,000)")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--repeat", type=int, default=21, help="repetitions for the medians")
    args = p.parse_args(argv)
    if not MODEL.exists():
        print(f"{MODEL} is missing", file=sys.stderr)
        return 1
    sm = prepare(MODEL)
    simulate(sm, horizon=60)  # compile and warm the caches
    single_runs(sm, args.repeat)
    for name in EVENT_HEAVY:
        if (ROOT / "models" / name).exists():
            heavy = prepare(ROOT / "models" / name)
            simulate(heavy, horizon=60)
            single_runs(heavy, max(5, args.repeat // 3), name)
    accuracy(max(3, args.repeat // 3))
    batch(sm, args.runs, args.jobs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
