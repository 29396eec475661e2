"""Time of the 100-run realistic repeatability study of point-to-point positioning (target < 30 s
on 2 cores), with the single-run time in the same process for scale.

Run: ``.venv/bin/python benchmarks/bench_ptp.py``
"""

from __future__ import annotations

import time

from passivearm.experiments import REALISTIC, make_ptp_plan, ptp_repeatability, run_plan


def main() -> None:
    plan = make_ptp_plan(variant=REALISTIC)
    start = time.perf_counter()
    run_plan(plan, variant=REALISTIC)
    single = time.perf_counter() - start
    start = time.perf_counter()
    study = ptp_repeatability(plan, runs=100, variant=REALISTIC, workers=2)
    hundred = time.perf_counter() - start
    print(f"100 realistic PTP runs on 2 workers: {hundred:.1f} s (target < 30 s); one run {single:.3f} s; "
          f"ratio {hundred / single:.0f} runs' worth; std {study.repeatability_std:.2e} rad")


if __name__ == "__main__":
    main()
