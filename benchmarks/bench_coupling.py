"""Speed of the coupling law, as ratios measured in one process (absolute times wander here).

1. 2-DOF seed arm: ``coupling_torque`` against a plain NumPy transcription of eq. (14)
   (the arm's M, b, J, Jdot qd as arrays, ``H = inv(J)``, ``inv(M2 H1)``, the products).
2. 6-joint URDF arm with 2 passive joints: ``coupling_torque`` against the Pinocchio calls it
   cannot avoid (mass matrix, bias, tip Jacobian and Jdot qd, one n x n solve).

Run: ``.venv/bin/python benchmarks/bench_coupling.py``
"""

from __future__ import annotations

import pathlib
import timeit

import numpy as np
import pinocchio as pin

import passivearm as pa

HERE = pathlib.Path(__file__).resolve().parent


def best(function, number: int, repeat: int = 7) -> float:
    """Best per-call time [s] over ``repeat`` batches of ``number`` calls."""
    return min(timeit.repeat(function, number=number, repeat=repeat)) / number


def two_link() -> float:
    arm = pa.TwoLinkArm()
    q, qd, acc = np.array([0.3, 1.2]), np.array([0.1, 0.2]), np.array([1.0])
    fast = best(lambda: pa.coupling_torque(arm, q, qd, acc, controlled=("y",)), 20000)
    literal = best(lambda: pa.eq14_torque(arm, q, qd, acc, ("y",), ("x",)), 2000)
    ratio = literal / fast
    print(f"2-DOF seed arm: coupling_torque {fast * 1e6:.2f} us, literal eq. (14) {literal * 1e6:.2f} us "
          f"-> {ratio:.1f}x faster (target >= 25x)")
    return ratio


def six_joint() -> float:
    arm = pa.load_urdf(HERE.parent / "examples" / "spatial6.urdf", passive=["j3", "j5"], tip="tool",
                       friction={"j1": 0.3, "j2": 0.3}, armature={"j1": 0.05, "j2": 0.05})
    model = arm.pinocchio_model
    data = model.createData()
    frame = model.getFrameId("tool")
    rng = np.random.default_rng(1)
    q, qd, acc = rng.uniform(-1, 1, 6), rng.normal(size=6), rng.normal(size=4)
    names = ("x", "y", "z", "q:j4")
    zero = np.zeros(6)
    world = pin.LOCAL_WORLD_ALIGNED

    def unavoidable():
        M = pin.crba(model, data, q)
        b = pin.nle(model, data, q, qd)
        pin.forwardKinematics(model, data, q, qd, zero)
        pin.getFrameClassicalAcceleration(model, data, frame, world)
        pin.computeJointJacobians(model, data, q)
        pin.getFrameJacobian(model, data, frame, world)
        return np.linalg.solve(M, b)

    ours = best(lambda: pa.coupling_torque(arm, q, qd, acc, controlled=names), 5000)
    floor = best(unavoidable, 5000)
    ratio = ours / floor
    print(f"6-joint URDF arm (2 passive): coupling_torque {ours * 1e6:.2f} us, unavoidable Pinocchio calls "
          f"{floor * 1e6:.2f} us -> {ratio:.2f}x their cost (target <= 2x)")
    return ratio


if __name__ == "__main__":
    two_link()
    six_joint()
