"""Monte-Carlo sweeps, timed in one process: 1,000 realistic runs of the seed's y step (3 s each,
payload and plant scale drawn per run, so each run also pre-simulates the nominal model) on every
engine, unsupervised and supervised (both compiled), beside a tuned pure-Python loop of one such
run (``bench_supervised.tuned_loop``), and 100 realistic PTP runs (compiled too). Targets of
issue 12: the 1,000 step runs in under 5 s on 2 cores, the 100 PTP runs in under 1 s.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [RUNS]`` (default 1000)
"""

import os
import sys
import time

from bench_supervised import tuned_loop

from passivearm.experiments.sweep import SweepSpec, sweep


def timed(spec, **options) -> float:
    start = time.perf_counter()
    sweep(spec, **options)
    return time.perf_counter() - start


def main(runs: int) -> None:
    settings = {"controlled": "y", "target": 0.05, "realistic": True, "duration": 3.0}
    spec = SweepSpec("step", {"payload": (0.0, 0.5), "mass-scale": (0.9, 1.1)}, runs=runs, seed=1, settings=settings)
    supervised = SweepSpec("step", spec.vary, runs=runs, seed=1, settings={**settings, "supervised": True})
    workers = os.cpu_count() or 1
    timed(SweepSpec("step", spec.vary, runs=2, seed=1, settings=settings), engine="serial")  # compile or load the kernel
    start = time.perf_counter()
    for _ in range(5):
        tuned_loop(1500)
    per_run_python = (time.perf_counter() - start) / 5
    times = {engine: timed(spec, engine=engine, workers=workers) for engine in ("threads", "serial", "processes", "dask")}
    times["threads, supervised"] = timed(supervised, engine="threads", workers=workers)
    print(f"realistic y step sweep, {runs} runs of 3 s, {workers} CPUs (target: under 5 s on 2 cores)")
    print(f"  a tuned pure-Python loop of one run: {per_run_python * 1e3:.0f} ms -> {per_run_python * runs:.0f} s serial")
    for engine, seconds in times.items():
        print(f"  {engine:>19}: {seconds:.2f} s ({seconds / runs * 1e3:.2f} ms a run; "
              f"{seconds / (per_run_python * runs):.3f} of the tuned loop serial)")
    ptp = SweepSpec("ptp", {"payload": (0.0, 0.3)}, runs=100, seed=1, settings={"realistic": True})
    timed(SweepSpec("ptp", ptp.vary, runs=1, seed=1, settings={"realistic": True}), engine="serial")  # plan once
    print("100 realistic PTP runs (payload drawn per run; target: under 1 s)")
    for engine in ("threads", "serial", "processes"):
        seconds = timed(ptp, engine=engine, workers=workers)
        print(f"  {engine:>9}: {seconds:.2f} s")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1000)
