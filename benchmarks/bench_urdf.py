"""URDF arms, in one process: the coupling law against the Pinocchio passes it needs, the
native plant's step with every brake holding (its streamlined RK4) against its general loop (the
one that tracks slipping brakes) -- both integrate the same arithmetic, so the trajectories agree
bit for bit -- and the closed loop per sample against the Pinocchio calls it makes. The arm is
the 6-joint example with two passive joints (`spatial6.urdf`).

Run: ``.venv/bin/python benchmarks/bench_urdf.py``
"""

import math
import pathlib
import tempfile

import numpy as np
import pinocchio as pin

import passivearm as pa
from passivearm.bench import best, ratio
from passivearm.models import EXAMPLE_ARMS
from passivearm.sim import make_plant


def law_passes(model, data, frame: int, q, qd, zero) -> None:
    """The Pinocchio passes the coupling law needs (what ``PinocchioArm.terms`` calls); ``zero``
    is a zero acceleration vector, made once by the caller as ``terms`` does."""
    pin.crba(model, data, q)
    pin.nle(model, data, q, qd)
    pin.forwardKinematics(model, data, q, qd, zero)
    pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    pin.computeJointJacobians(model, data)
    pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "spatial6.urdf"
        path.write_text(EXAMPLE_ARMS["spatial6.urdf"])
        arm = pa.load_urdf(path, passive=["j3", "j5"], tip="tool", friction={"j1": 0.3, "j2": 0.3},
                           armature={"j1": 0.05, "j2": 0.05})
    model, data = arm.pinocchio_model, arm.pinocchio_model.createData()
    frame, world, zero = model.getFrameId("tool"), pin.LOCAL_WORLD_ALIGNED, np.zeros(6)
    rng = np.random.default_rng(1)
    q, qd, acc = rng.uniform(-1, 1, 6), rng.normal(size=6), rng.normal(size=4)
    names = ("x", "y", "z", "q:j4")

    def law():
        return pa.coupling_torque(arm, q, qd, acc, controlled=names)

    def passes():
        return law_passes(model, data, frame, q, qd, zero)

    assert np.allclose(law(), pa.coupling_torque(arm.with_dynamics("pinocchio"), q, qd, acc, controlled=names),
                       rtol=1e-9, atol=1e-9)  # the compiled law and the Pinocchio law agree
    middle, low, high = ratio(law, passes, 5000)
    print(f"6-joint arm: coupling_torque {best(law, 5000) * 1e6:.2f} us, the Pinocchio passes it needs "
          f"{best(passes, 5000) * 1e6:.2f} us -> {middle:.2f}x (range {low:.2f}-{high:.2f}x over 9 alternating "
          f"rounds; issue 12's target: <= 1.5x)")

    fast, general = make_plant(arm), make_plant(arm)
    general.set_holding_torques({i: 1e300 for i in range(len(arm.passive))})  # finite: the general loop (never slips here)
    state = fast.reset(q, qd * 0.1, (False, False))
    tau = np.zeros(arm.r)
    a, b = fast.advance(state, tau, 0.002, (False, False)), general.advance(state, tau, 0.002, (False, False))
    assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd)
    t_fast = best(lambda: fast.advance(state, tau, 0.002, (False, False)), 2000)
    t_general = best(lambda: general.advance(state, tau, 0.002, (False, False)), 2000)
    aba = best(lambda: pin.aba(model, data, q, qd, zero), 20000)
    calls = 4 * fast.substeps
    print(f"native plant, one 2 ms sample ({calls} aba calls of {aba * 1e6:.2f} us): {t_fast * 1e6:.1f} us streamlined, "
          f"{t_general * 1e6:.1f} us general ({t_general / t_fast:.2f}x); {t_fast / (calls * aba):.1f}x its Pinocchio calls")
    assert math.isfinite(t_fast)

    # The closed loop (issue 12's target: within 3x of the Pinocchio calls it makes), on the stock
    # UR5 (example-robot-data, fetched and cached by examples/example_robots.py), wrist 3 passive:
    # a 1 s move of the tip 0.1 m in y, wrists 1 and 2 held as joint coordinates, unsupervised,
    # per sample; against one sample's Pinocchio calls: the law's passes, the controller's readout
    # (placements and frame, the frame Jacobian) and the plant's 8 aba.
    import sys

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "examples"))
    import example_robots

    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.coordinates import coordinates
    from passivearm.plan import Quintic
    from passivearm.sim import Phase, simulate

    ur5 = pa.load_urdf(example_robots.urdf("ur5"), passive=["wrist_3_joint"], tip="tool0")
    start = np.array([0.0, -1.2, 1.2, -np.pi / 2, -np.pi / 2, 0.0])
    task = ("x", "y", "z", "q:wrist_1_joint", "q:wrist_2_joint")
    values = coordinates(ur5, task).value(ur5, start)

    def phases(arm):
        move = Quintic(values.tolist(), (values + [0, 0.1, 0, 0, 0]).tolist(), 1.0)
        return [Phase(1.0, OperationalController(arm, task, move, triple_pole_gains(8.0), tol=1e-3), (False,))]

    compiled, on_pinocchio = phases(ur5), phases(ur5.with_dynamics("pinocchio"))
    run = simulate(make_plant(ur5), compiled, start, supervision=None)
    assert run.stopped is None, run.stopped
    reference_run = simulate(make_plant(ur5.with_dynamics("pinocchio")), on_pinocchio, start, supervision=None)
    assert np.allclose(run.q, reference_run.q, atol=1e-9)  # the compiled dynamics and Pinocchio's: the same run

    def loop():
        simulate(make_plant(ur5), compiled, start, supervision=None)

    def loop_on_pinocchio():
        simulate(make_plant(ur5.with_dynamics("pinocchio")), on_pinocchio, start, supervision=None)

    model, data = ur5.pinocchio_model, ur5.pinocchio_model.createData()
    frame, q, qd = model.getFrameId("tool0"), run.q[200], run.qd[200]

    def calls():
        law_passes(model, data, frame, q, qd, zero)
        pin.framesForwardKinematics(model, data, q)
        pin.computeFrameJacobian(model, data, q, frame, world)
        for _ in range(8):
            pin.aba(model, data, q, qd, zero)

    def reference():  # as many samples' worth of those calls as the run has samples
        for _ in range(len(run.t)):
            calls()

    middle, low, high = ratio(loop, reference, 1, rounds=9)
    per_sample = best(loop, 1, repeat=5) / len(run.t)
    print(f"stock UR5 closed loop, one sample ({len(run.t)} samples, unsupervised, the tree engine): "
          f"{per_sample * 1e6:.1f} us, the Pinocchio calls a loop on Pinocchio makes {best(calls, 2000) * 1e6:.1f} us "
          f"-> {middle:.2f}x (range {low:.2f}-{high:.2f}x over 9 alternating rounds; target: <= 1.0x)")

    def python_loop():
        simulate(make_plant(ur5), compiled, start, supervision=None, compiled=False)

    middle, low, high = ratio(python_loop, reference, 1, rounds=5)
    print(f"the same loop on the Python cycle (compiled=False): {middle:.2f}x the Pinocchio calls "
          f"(range {low:.2f}-{high:.2f}x)")
    middle, low, high = ratio(loop_on_pinocchio, loop, 1, rounds=5)
    print(f"the same loop with dynamics='pinocchio' (every quantity a Pinocchio call): {middle:.2f}x the compiled "
          f"one (range {low:.2f}-{high:.2f}x)")

    def supervised():  # the default supervisor: its model prediction, one forward dynamics a sample
        assert simulate(make_plant(ur5), compiled, start).stopped is None

    middle, low, high = ratio(supervised, reference, 1, rounds=5)
    print(f"the same loop supervised: {best(supervised, 1, repeat=3) / len(run.t) * 1e6:.1f} us a sample -> "
          f"{middle:.2f}x the Pinocchio calls (range {low:.2f}-{high:.2f}x; target: <= 1.5x)")

    # A 200-run move sweep of that UR5 (the tip 10 cm, the tool axis kept, payload and gains drawn
    # per run) on a process pool, against one run of it in this process.
    import os
    import time

    from passivearm.experiments.sweep import run_one, sweep
    from passivearm.experiments.sweep.spec import sweep_spec

    to = (coordinates(ur5, ("x", "y", "z")).value(ur5, start) + [0.0, 0.1, 0.0]).tolist()
    spec = sweep_spec("move", [("payload", (0.0, 0.3)), ("lam", (6.0, 10.0))], runs=200, seed=1,
                      arm_file=pa.ArmFile(example_robots.urdf("ur5"), ["wrist_3_joint"], "tool0", {"effort": 100.0}),
                      start=start, controlled=["x", "y", "z", "rx", "ry"], to=to)
    run_one(spec, 0)  # load the arm in this process once
    one = min(_seconds(lambda: run_one(spec, 0)) for _ in range(3))
    workers = os.cpu_count() or 1
    for engine in ("threads", "processes"):  # threads: what "auto" picks (the tree engine releases the GIL)
        start_time = time.perf_counter()
        table = sweep(spec, engine=engine, workers=workers)
        total = time.perf_counter() - start_time
        assert len(table) == 200 and (table["stopped"] == "").all(), table["stopped"].unique()
        print(f"200-run UR5 move sweep on {workers} {engine}: {total:.1f} s, {total / 200 * 1e3:.0f} ms a run "
              f"against one run alone {one * 1e3:.0f} ms ({total / 200 / one:.2f}x; {workers} workers would make it "
              f"{1 / workers:.2f}x at best)")


def _seconds(function) -> float:
    import time

    start = time.perf_counter()
    function()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
