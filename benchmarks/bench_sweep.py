"""Monte-Carlo sweeps, timed in one process: 1,000 realistic runs of the seed's y step (3 s each,
payload and plant scale drawn per run, so each run also pre-simulates the nominal model) on every
engine, beside the per-run cost of the Python loop (the same runs, supervised), and 100 realistic
PTP runs (compiled too), each beside the Python loop. Targets of issue 12: the 1,000 step runs
in under 5 s on 2 cores, the 100 PTP runs in under 1 s.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [RUNS]`` (default 1000)
"""

import os
import sys
import time

from passivearm.experiments.sweep import SweepSpec, sweep


def timed(spec, **options) -> float:
    start = time.perf_counter()
    sweep(spec, **options)
    return time.perf_counter() - start


def main(runs: int) -> None:
    settings = {"controlled": "y", "target": 0.05, "realistic": True, "duration": 3.0}
    spec = SweepSpec("step", {"payload": (0.0, 0.5), "mass-scale": (0.9, 1.1)}, runs=runs, seed=1, settings=settings)
    python = SweepSpec("step", spec.vary, runs=20, seed=1, settings={**settings, "supervised": True})
    workers = os.cpu_count() or 1
    timed(SweepSpec("step", spec.vary, runs=2, seed=1, settings=settings), engine="serial")  # compile or load the kernel
    per_run_python = timed(python, engine="serial") / python.runs
    times = {engine: timed(spec, engine=engine, workers=workers) for engine in ("threads", "serial", "processes", "dask")}
    print(f"realistic y step sweep, {runs} runs of 3 s, {workers} CPUs (target: under 5 s on 2 cores)")
    print(f"  the Python loop (supervised): {per_run_python * 1e3:.0f} ms a run -> {per_run_python * runs:.0f} s serial")
    for engine, seconds in times.items():
        print(f"  {engine:>9}: {seconds:.2f} s ({seconds / runs * 1e3:.2f} ms a run; "
              f"{per_run_python * runs / seconds:.0f}x the Python loop serial)")
    ptp = SweepSpec("ptp", {"payload": (0.0, 0.3)}, runs=100, seed=1, settings={"realistic": True})
    ptp_python = SweepSpec("ptp", ptp.vary, runs=10, seed=1, settings={"realistic": True, "supervised": True})
    timed(SweepSpec("ptp", ptp.vary, runs=1, seed=1, settings={"realistic": True}), engine="serial")  # plan once
    per_run = timed(ptp_python, engine="serial") / ptp_python.runs
    print(f"100 realistic PTP runs (payload drawn per run; target: under 1 s); the Python loop (supervised) "
          f"{per_run * 1e3:.0f} ms a run -> {per_run * 100:.1f} s serial")
    for engine in ("threads", "serial", "processes"):
        seconds = timed(ptp, engine=engine, workers=workers)
        print(f"  {engine:>9}: {seconds:.2f} s")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1000)
