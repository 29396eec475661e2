"""What starting costs, as a new user meets it: fresh processes, each the median of several starts
(issue 33's targets in brackets).

- ``python -c "import passivearm"`` (<= 0.5 s) and ``python -c "pass"``, the interpreter alone;
- ``passivearm --help`` and ``passivearm --version`` (<= 0.3 s);
- ``passivearm sweep step --runs 1`` (<= 1.5 s), a run of a few ms with its table and figure;
- ``passivearm sweep step --controlled y --target 0.05 --realistic --runs 1000 --vary payload=0:0.5
  --vary mass-scale=0.9:1.1`` against 1,000 tuned pure-Python runs of the same step measured in
  this process (``bench_supervised.tuned_loop``: the fastest a Python loop of the run gets; <= 0.25).

The numba kernels are compiled and cached beforehand (a first start after an install compiles
them: ``make venv`` does). Run: ``.venv/bin/python benchmarks/bench_startup.py [STARTS]`` (default 5)
"""

import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

from bench_supervised import tuned_loop

PYTHON = sys.executable
COMMAND = [PYTHON, "-m", "passivearm"]
SWEEP = ["sweep", "step", "--controlled", "y", "--target", "0.05", "--realistic", "--runs", "1000",
         "--vary", "payload=0:0.5", "--vary", "mass-scale=0.9:1.1"]


def started(argv, starts: int) -> float:
    """The median wall time of ``starts`` fresh processes of ``argv`` [s] (each must succeed)."""
    times = []
    for _ in range(starts):
        with tempfile.TemporaryDirectory() as folder:
            argv_here = [str(pathlib.Path(folder) / "out") if a == "{out}" else a for a in argv]
            begin = time.perf_counter()
            subprocess.run(argv_here, check=True, capture_output=True)
            times.append(time.perf_counter() - begin)
    return statistics.median(times)


def main(starts: int) -> None:
    started(COMMAND + ["sweep", "step", "--runs", "1", "--out", "{out}"], 1)  # kernels cached
    rows = [
        ("python -c pass (the interpreter)", [PYTHON, "-c", "pass"], None),
        ("import passivearm", [PYTHON, "-c", "import passivearm"], 0.5),
        ("passivearm --help", COMMAND + ["--help"], 0.3),
        ("passivearm --version", COMMAND + ["--version"], 0.3),
        ("passivearm sweep step --runs 1", COMMAND + ["sweep", "step", "--runs", "1", "--out", "{out}"], 1.5),
    ]
    print(f"median of {starts} fresh processes each:")
    for label, argv, target in rows:
        took = started(argv, starts)
        print(f"  {label:<36} {took:6.2f} s" + (f"   (target <= {target} s)" if target else ""))
    sweep_time = started(COMMAND + SWEEP + ["--out", "{out}"], max(1, starts // 2))
    begin = time.perf_counter()
    for _ in range(1000):
        tuned_loop(1500)  # 3 s at 2 ms, the sweep's run
    tuned = time.perf_counter() - begin
    print(f"  the 1,000-run realistic sweep, a fresh process: {sweep_time:.2f} s; 1,000 tuned pure-Python runs of "
          f"the step in this process: {tuned:.2f} s; ratio {sweep_time / tuned:.2f} (target <= 0.25)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
