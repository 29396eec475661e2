"""Time of the 100-run realistic repeatability study of point-to-point positioning (target < 30 s
on 2 cores), with the single-run time (see passivearm.bench).

Run: ``.venv/bin/python benchmarks/bench_ptp.py``
"""

from passivearm.bench import report

if __name__ == "__main__":
    print("\n".join(report(["ptp"])))
