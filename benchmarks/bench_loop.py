"""Speed of the closed loop: a 10 s run at 2 ms sampling (5 000 control steps) on the seed's arm,
on the native engine and on MuJoCo, measured in one process; prints both and their ratio.

Run: ``.venv/bin/python benchmarks/bench_loop.py``
"""

from __future__ import annotations

import time

import passivearm as pa
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.experiments import seed_start
from passivearm.plan import Step
from passivearm.sim import Phase, make_plant, simulate


def run(engine: str) -> float:
    arm = pa.TwoLinkArm()
    controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0))
    plant = make_plant(arm, engine=engine)
    start = time.perf_counter()
    result = simulate(plant, [Phase(10.0, controller, (False,), "y controlled")], seed_start(arm))
    elapsed = time.perf_counter() - start
    assert len(result.t) == 5001
    return elapsed


def main() -> None:
    run("native"), run("mujoco")  # warm up
    native = min(run("native") for _ in range(3))
    mujoco = min(run("mujoco") for _ in range(3))
    print(f"10 s closed loop, 5000 steps: native {native:.3f} s (target < 0.25 s), MuJoCo {mujoco:.3f} s; "
          f"native/MuJoCo = {native / mujoco:.2f} (target <= 1)")


if __name__ == "__main__":
    main()
