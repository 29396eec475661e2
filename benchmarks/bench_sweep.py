"""A realistic Monte-Carlo sweep of the seed's y step (3 s runs, payload and plant scale drawn per
run): serial in this process against the local process pool and a Dask LocalCluster, in one
process, with the per-run cost of the Python path (the reference the issue's compiled engine is
to beat: 1,000 runs in under 5 s on 2 cores).

Run: ``.venv/bin/python benchmarks/bench_sweep.py [RUNS]`` (default 40)
"""

import os
import sys
import time

from passivearm.experiments.sweep import SweepSpec, sweep


def main(runs: int) -> None:
    spec = SweepSpec("step", {"payload": (0.0, 0.5), "mass-scale": (0.9, 1.1)}, runs=runs, seed=1,
                     settings={"controlled": "y", "target": 0.05, "realistic": True, "duration": 3.0})
    workers = os.cpu_count() or 1
    times = {}
    for engine in ("serial", "processes", "dask"):
        start = time.perf_counter()
        sweep(spec, engine=engine, workers=workers)
        times[engine] = time.perf_counter() - start
    per_run = times["serial"] / runs
    print(f"realistic y step sweep, {runs} runs of 3 s, {workers} CPUs")
    print(f"  serial: {times['serial']:.2f} s ({per_run * 1e3:.0f} ms a run; 1,000 runs would take "
          f"{per_run * 1000 / workers:.0f} s on {workers} cores at perfect scaling; target 5 s)")
    for engine in ("processes", "dask"):
        print(f"  {engine}: {times[engine]:.2f} s ({times['serial'] / times[engine]:.2f}x serial)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
