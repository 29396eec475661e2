"""Speed measurements behind ``passivearm bench`` and ``benchmarks/``: ratios measured in one
process, since absolute times on a shared machine wander. Nothing here is a test."""

from __future__ import annotations

import pathlib
import tempfile
import time
import timeit

import numpy as np
import pinocchio as pin

from .coupling import coupling_torque, eq14_torque
from .errors import ConfigurationError
from .models.chain import EXAMPLE_ARMS
from .models.two_link import TwoLinkArm
from .models.urdf import load_urdf


def best(function, number: int, repeat: int = 7) -> float:
    """Best per-call time [s] over ``repeat`` batches of ``number`` calls."""
    return min(timeit.repeat(function, number=number, repeat=repeat)) / number


def ratio(function, reference, number: int, rounds: int = 9) -> tuple[float, float, float]:
    """``function``'s time over ``reference``'s, timed in alternating batches of ``number`` calls
    (so that a noisy neighbour slows both alike): ``(median, lowest, highest)`` over ``rounds``.

    Parameters
    ----------
    function, reference : callable
        Called with no arguments.
    number : int
        Calls per batch.
    rounds : int
        Pairs of batches.

    Returns
    -------
    median, lowest, highest : float
        Ratios of per-call times.
    """
    ratios = []
    for _ in range(rounds):
        ours = timeit.timeit(function, number=number)
        theirs = timeit.timeit(reference, number=number)
        ratios.append(ours / theirs)
    ratios.sort()
    return ratios[len(ratios) // 2], ratios[0], ratios[-1]


def coupling_two_link() -> dict:
    """2-DOF seed arm: ``coupling_torque`` against a plain NumPy transcription of eq. (14)."""
    arm = TwoLinkArm()
    q, qd, acc = np.array([0.3, 1.2]), np.array([0.1, 0.2]), np.array([1.0])
    fast = best(lambda: coupling_torque(arm, q, qd, acc, controlled=("y",)), 20000)
    literal = best(lambda: eq14_torque(arm, q, qd, acc, ("y",), ("x",)), 2000)
    return {"coupling_torque_s": fast, "literal_eq14_s": literal, "speedup": literal / fast, "target": ">= 25"}


def coupling_six_joint() -> dict:
    """6-joint URDF arm, 2 passive: ``coupling_torque`` against the Pinocchio calls it cannot avoid
    (mass matrix, bias, tip Jacobian and Jdot qd, one n x n solve)."""
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "spatial6.urdf"
        path.write_text(EXAMPLE_ARMS["spatial6.urdf"])
        arm = load_urdf(path, passive=["j3", "j5"], tip="tool", friction={"j1": 0.3, "j2": 0.3},
                        armature={"j1": 0.05, "j2": 0.05})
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

    ours = best(lambda: coupling_torque(arm, q, qd, acc, controlled=names), 5000)
    floor = best(unavoidable, 5000)
    return {"coupling_torque_s": ours, "unavoidable_s": floor, "ratio": ours / floor, "target": "<= 2"}


def closed_loop(engine: str, supervised: bool = True, compiled: bool = False) -> float:
    """Seconds for a 10 s closed loop at 2 ms (5000 control steps) on the seed's arm, with the
    default supervisor or without one, on the Python loop (or with ``compiled`` the compiled engine)."""
    from .control import OperationalController, triple_pole_gains
    from .experiments.scenarios import seed_start
    from .plan import Step
    from .sim import Phase, make_plant, simulate

    arm = TwoLinkArm()
    controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0))
    plant = make_plant(arm, engine=engine)
    start = time.perf_counter()
    options = {"compiled": compiled} if supervised else {"supervision": None, "compiled": compiled}
    result = simulate(plant, [Phase(10.0, controller, (False,), "y controlled")], seed_start(arm), **options)
    elapsed = time.perf_counter() - start
    assert len(result.t) == 5001
    return elapsed


def loop() -> dict:
    """The closed loop on the native engine and on MuJoCo (supervised), and native unsupervised; best of three each."""
    closed_loop("native"), closed_loop("mujoco")  # warm up
    native = min(closed_loop("native") for _ in range(3))
    bare = min(closed_loop("native", supervised=False) for _ in range(3))
    mujoco = min(closed_loop("mujoco") for _ in range(3))
    return {"native_s": native, "unsupervised_s": bare, "mujoco_s": mujoco, "ratio": native / mujoco,
            "supervision_ratio": native / bare, "target": "native < 0.25 s, ratio <= 1"}


def compiled_loop(realistic: bool) -> dict:
    """The 10 s loop of the seed's arm (unsupervised) on the compiled engine against the Python loop,
    best of three each, and how far apart their trajectories are."""
    from .control import OperationalController, triple_pole_gains
    from .experiments import REALISTIC
    from .experiments.scenarios import seed_start
    from .plan import Step
    from .sim import IDEAL_ACTUATOR, IDEAL_SENSORS, Phase, make_plant, simulate

    arm = TwoLinkArm(effort=20.0)
    sensors, actuator = (REALISTIC.sensors, REALISTIC.actuator) if realistic else (IDEAL_SENSORS, IDEAL_ACTUATOR)

    def run(compiled):
        controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
        plant = make_plant(arm, passive_coulomb=REALISTIC.passive_coulomb if realistic else 0.0)
        start = time.perf_counter()
        result = simulate(plant, [Phase(10.0, controller, (False,))], seed_start(arm), sensors=sensors,
                          actuator=actuator, seed=1, supervision=None, compiled=compiled)
        return time.perf_counter() - start, result

    run(True)  # compile (or load numba's cache)
    python = min(run(False)[0] for _ in range(3))
    fast = min(run(True)[0] for _ in range(3))
    difference = float(abs(run(True)[1].q - run(False)[1].q).max())
    return {"python_s": python, "compiled_s": fast, "speedup": python / fast, "max_dq": difference,
            "target": ">= 20x, same trajectory"}


def ptp_repeatability_time(runs: int = 100, workers: int = 2) -> dict:
    """Seconds for the realistic PTP repeatability study, and for one run."""
    from .experiments import REALISTIC, make_ptp_plan, ptp_repeatability, run_plan

    plan = make_ptp_plan(variant=REALISTIC)
    start = time.perf_counter()
    run_plan(plan, variant=REALISTIC)
    single = time.perf_counter() - start
    start = time.perf_counter()
    study = ptp_repeatability(plan, runs=runs, variant=REALISTIC, workers=workers)
    total = time.perf_counter() - start
    return {"runs": runs, "total_s": total, "single_s": single, "std_rad": study.repeatability_std, "target": "< 30 s"}


def _coupling_lines() -> list[str]:
    two, six = coupling_two_link(), coupling_six_joint()
    return [
        f"2-DOF seed arm: coupling_torque {two['coupling_torque_s'] * 1e6:.2f} us, literal eq. (14) "
        f"{two['literal_eq14_s'] * 1e6:.2f} us -> {two['speedup']:.1f}x faster (target >= 25x)",
        f"6-joint URDF arm (2 passive): coupling_torque {six['coupling_torque_s'] * 1e6:.2f} us, unavoidable Pinocchio "
        f"calls {six['unavoidable_s'] * 1e6:.2f} us -> {six['ratio']:.2f}x their cost (target <= 2x)",
    ]


def _loop_lines() -> list[str]:
    closed = loop()
    return [f"10 s closed loop, 5000 steps: native {closed['native_s']:.3f} s supervised, "
            f"{closed['unsupervised_s']:.3f} s without the supervisor (x{closed['supervision_ratio']:.2f}; target < 0.25 s), "
            f"MuJoCo {closed['mujoco_s']:.3f} s supervised; native/MuJoCo = {closed['ratio']:.2f} (target <= 1)"]


def _compiled_lines() -> list[str]:
    lines = []
    for realistic in (False, True):
        c = compiled_loop(realistic)
        lines.append(f"compiled engine, 10 s loop ({'realistic' if realistic else 'ideal'}, unsupervised): "
                     f"{c['compiled_s'] * 1e3:.2f} ms against the Python loop's {c['python_s']:.3f} s -> "
                     f"{c['speedup']:.0f}x (target >= 20x); trajectories differ by {c['max_dq']:.1e} rad")
    return lines


def _ptp_lines() -> list[str]:
    ptp = ptp_repeatability_time()
    return [f"{ptp['runs']} realistic PTP runs (passivearm ptp --runs; compiled, unsupervised): {ptp['total_s']:.2f} s "
            f"(target < 30 s); one supervised run (compiled too) {ptp['single_s']:.3f} s; std {ptp['std_rad']:.2e} rad"]


SECTIONS = {"coupling": _coupling_lines, "loop": _loop_lines, "compiled": _compiled_lines, "ptp": _ptp_lines}


def report(sections=tuple(SECTIONS)) -> list[str]:
    """The measurements of ``sections`` (``coupling``, ``loop``, ``ptp``; empty: all), one line each."""
    if isinstance(sections, str):
        raise ConfigurationError(f"sections must be a sequence of names, got {sections!r}")
    unknown = [name for name in sections if name not in SECTIONS]
    if unknown:
        raise ConfigurationError(f"unknown bench section {unknown[0]!r}; valid sections are {list(SECTIONS)}")
    return [line for name in sections or SECTIONS for line in SECTIONS[name]()]
