"""Compile the numba kernels once, at set-up (``make venv`` runs ``python -m passivearm._warm``).

numba compiles a kernel on its first call and caches it beside its source; on a fresh install the
first URDF run would otherwise spend about 13 s compiling the tree dynamics and the fused law, and
the first compiled seed-arm or tree-engine run a few seconds more. This runs the paths that
compile them: a short move of the example 3-joint arm (the coupling law, the plant's RK4, the
readout, the run's record; a stop with the elbow braked), the same arm on the tree engine and a
compiled step of the seed's arm. Nothing is written but numba's cache.
"""

from __future__ import annotations

import pathlib
import tempfile
import time

import numpy as np


def main() -> int:
    from .control import OperationalController, triple_pole_gains
    from .experiments.move import move_scenario
    from .experiments.scenarios import IDEAL, REALISTIC, seed_start
    from .models import EXAMPLE_ARMS, TwoLinkArm
    from .models.urdf import load_urdf
    from .plan import Step
    from .sim import ActuatorModel, Phase, SensorModel, make_plant, simulate

    began = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "planar3.urdf"
        path.write_text(EXAMPLE_ARMS["planar3.urdf"])
        arm = load_urdf(path, passive=["elbow"], tip="tool", gravity=(0.0, -9.81, 0.0))
    q, still = np.array([0.3, 0.9, -0.6]), np.zeros(3)
    move_scenario(arm, ("x", "z"), [0.55, -0.4], start=q, duration=0.2, hold=0.05)
    arm.terms(q, still)
    arm.mass_matrix(q)
    arm.bias(q, still)
    arm.forward_dynamics(q, still, still, (1,))  # the elbow held
    tree_move = OperationalController(arm, ("x", "z"), Step([0.55, -0.4]), triple_pole_gains(10.0))
    encoders = SensorModel(counts_per_rev=(8192.0,) * 3, velocity="difference", velocity_cutoff_hz=40.0)
    for sensors, actuator in ((IDEAL.sensors, IDEAL.actuator), (encoders, ActuatorModel(torque_noise=0.01))):
        # the tree engine (URDF arms, unsupervised), exact and realistic sensing
        simulate(make_plant(arm), [Phase(0.02, tree_move, (False,))], q, sensors=sensors, actuator=actuator, seed=0,
                 supervision=None)
    seed_arm = TwoLinkArm()
    for variant in (IDEAL, REALISTIC):  # the seed arm's whole-run engine, exact and realistic sensing
        controller = OperationalController(seed_arm, ("y",), Step([0.05]), triple_pole_gains(10.0))
        simulate(make_plant(seed_arm), [Phase(0.1, controller, (False,))], seed_start(seed_arm), sensors=variant.sensors,
                 actuator=variant.actuator, seed=0, supervision=None)
    print(f"passivearm: numba kernels compiled and cached in {time.perf_counter() - began:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
