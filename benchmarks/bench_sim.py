"""Simulator benchmarks: medians, and the ratio against solve_ivp with events on the same runs.

    python benchmarks/bench_sim.py              # everything, with a 10,000-run batch on 2 cores
    python benchmarks/bench_sim.py --runs 1000  # a smaller batch
    python benchmarks/bench_sim.py --ivp-runs 1000  # solve_ivp on the first 1,000 runs only (~25 ms each)

Reported (the issue's targets in brackets):
1. one 60 s highway run of S-MOHA + HIT (< 20 ms), for three leader inputs; exact vs solve_ivp
   (DOP853, rtol 1e-10, atol 1e-12) on the same run, the ratio (>= 20x), and how far apart they are
   (max relative state difference on the output grid, max event-time difference); the same for
   two event-heavy models (PD + HIT, M-MOHA + BD: tens of jumps per run);
2. accuracy against a closed form (the Helly law behind a constant-speed leader): both errors
   (the accuracy measure: max |gap error| in m over 600 s);
3. a batch of N runs from the initial set with random leader inputs on 2 worker processes
   (10,000 in < 60 s), and solve_ivp on the same runs with the same workers and the same per-run
   summaries (all N unless --ivp-runs); then solve_ivp's step cap (0.5 s on the ivp path) against
   larger ones and none, on 200 runs in this process (no workers: the exact side's share of a
   pool's start would otherwise count).
Timings are CPU medians of repeated runs in this process, the two integrators' repetitions
interleaved; the batch: wall clock and CPU time (this process and its workers: on a shared
machine the wall clock follows the neighbours, the CPU time much less).  BLAS threads compete
with the worker processes, so set OPENBLAS_NUM_THREADS=1 (done below, before numpy loads).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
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


def timed_batch(sm, n: int, jobs: int, **settings) -> tuple[list[dict], float, float]:
    """run_batch's rows, wall time and CPU time: this process's and its workers' (run_batch joins
    its pool before it returns, so the workers are counted), which the machine's load barely changes."""
    def cpu() -> float:
        a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime

    c0, t0 = cpu(), time.perf_counter()
    rows = run_batch(sm, n, 1, settings=dict(settings, horizon=60.0), jobs=jobs)
    return rows, time.perf_counter() - t0, cpu() - c0


def agree(rows, ref) -> tuple[bool, float]:
    """(same statuses and jumps on every run, largest |min_gap difference| in m)."""
    same = all(a["status"] == b["status"] and a["jumps"] == b["jumps"] for a, b in zip(rows, ref, strict=True))
    return same, max(abs(a["min_gap"] - b["min_gap"]) for a, b in zip(rows, ref, strict=True))


CAPS = (0.5, 1.0, 2.0, math.inf)  # solve_ivp's largest step; 0.5 s is the ivp path's (Settings.max_step)


def batch(sm, runs: int, jobs: int, ivp_runs: int, cap_runs: int) -> None:
    for integrator in ("auto", "ivp"):  # untimed: the imports and caches the first batch would pay for
        run_batch(sm, 2, 1, settings={"horizon": 60.0, "integrator": integrator}, jobs=1)
    load = os.getloadavg()[0]
    print(f"3. batch: {runs} runs of 60 s, initial states drawn from the set, random leader inputs, {jobs} workers "
          f"(load {load:.1f}); CPU = this process + its workers")
    rows, wall, cpu = timed_batch(sm, runs, jobs)
    print(f"   exact                {wall:8.2f} s wall {cpu:8.2f} s CPU ({cpu / runs * 1e3:.2f} ms per run); "
          f"collisions: {sum(bool(r.get('collision')) for r in rows)}; statuses: {sorted({r['status'] for r in rows})}")
    # the baseline on the same runs (all of them unless --ivp-runs), with the same workers and summaries
    n_ivp = min(ivp_runs or runs, runs)
    ex, wall_ex, cpu_ex = (rows, wall, cpu) if n_ivp == runs else timed_batch(sm, n_ivp, jobs)
    ref, wall_ivp, cpu_ivp = timed_batch(sm, n_ivp, jobs, integrator="ivp")
    same, d = agree(ex, ref)
    which = "the same" if n_ivp == runs else f"the first {n_ivp}"
    print(f"   solve_ivp            {wall_ivp:8.2f} s wall {cpu_ivp:8.2f} s CPU "
          f"({cpu_ivp / n_ivp * 1e3:.2f} ms per run) on {which} runs (the ivp path: DOP853, rtol 1e-10, "
          f"atol 1e-12, max step 0.5 s)")
    if n_ivp != runs:
        print(f"   exact                {wall_ex:8.2f} s wall {cpu_ex:8.2f} s CPU on those {n_ivp} runs")
    print(f"   ratio {cpu_ivp / cpu_ex:.1f}x (CPU), {wall_ivp / wall_ex:.1f}x (wall); same statuses and jumps: {same}; "
          f"max |min_gap difference| {d:.1e} m (load {os.getloadavg()[0]:.1f})")
    if n_ivp == runs and runs >= 1000:  # the load may have changed during the baseline: the exact batch again
        _, wall2, cpu2 = timed_batch(sm, runs, jobs)
        print(f"   exact, again         {wall2:8.2f} s wall {cpu2:8.2f} s CPU; ratio {cpu_ivp / cpu2:.1f}x (CPU), "
              f"{wall_ivp / wall2:.1f}x (wall)")
    # solve_ivp's step cap is for robustness (a dip shorter than a step can be missed), not accuracy:
    # what it costs, and the accuracy without it, on the first cap_runs runs (both sides on those runs)
    n_cap = min(cap_runs, runs)
    timed = [timed_batch(sm, n_cap, 1) for _ in range(3)]
    ex, cpu_ex = timed[0][0], statistics.median(c for _, _, c in timed)
    print(f"   solve_ivp's largest step, on the first {n_cap} runs, no workers (exact: {cpu_ex / n_cap * 1e3:.2f} ms "
          "CPU per run, median of 3):")
    first = None
    for cap in CAPS:
        ref, _, cpu_ivp = timed_batch(sm, n_cap, 1, integrator="ivp", max_step=cap)
        first = first or cpu_ivp
        same, d = agree(ex, ref)
        print(f"     max step {cap:>4} s: {cpu_ivp / n_cap * 1e3:6.2f} ms CPU per run ({cpu_ivp / first:.2f} of the "
              f"0.5 s cap's), ratio {cpu_ivp / cpu_ex:5.1f}x; same statuses and jumps: {same}; "
              f"max |min_gap difference| {d:.1e} m")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10_000, help="batch size (default 10,000)")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--repeat", type=int, default=21, help="repetitions for the medians")
    p.add_argument("--ivp-runs", type=int, default=0,
                   help="run the solve_ivp batch on the first K runs only, and the exact one again on those "
                        "(default: all of them)")
    p.add_argument("--cap-runs", type=int, default=200, help="runs for the solve_ivp step-cap comparison")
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
    batch(sm, args.runs, args.jobs, args.ivp_runs, args.cap_runs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
