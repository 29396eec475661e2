"""The seed arm's supervised runs at compiled speed (issue 20), each measured in one process against
a tuned pure-Python loop of the same physics: the seed's y step from x = 0.4 m, y = 0 (lambda = 10,
ideal sensing), 5,000 samples at 2 ms, the coupling law, the native plant's RK4 and the supervisor's
default checks (step check with the model's acceleration, brake creep, the model's window
prediction, saturation, crossing), written with floats over the seed arm's closed-form functions
(``passivearm.models.two_link``: the very functions the compiled kernel compiles in), no NumPy and
no object per sample. That is the fastest a Python loop of this run gets; ``simulate`` adds the
record and the result on top.

Printed: the compiled supervised 10 s loop over the tuned loop (target <= 0.2); the supervised
Python loop (``simulate(compiled=False)``) over the tuned loop; a 1,000-run supervised realistic
sweep of the step (threads over the compiled engine) over 1,000 tuned runs (target <= 0.25).

Run: ``.venv/bin/python benchmarks/bench_supervised.py``
"""

import math
import time

from passivearm import TwoLinkArm
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.experiments import seed_start
from passivearm.experiments.sweep import SweepSpec, sweep
from passivearm.models.two_link import accelerations_of, advance_of, coordinate_of, direct_form_of
from passivearm.plan import Step
from passivearm.sim import Phase, make_plant, simulate
from passivearm.supervisor import Supervision

DT, TARGET = 0.002, 0.05


def tuned_loop(samples: int = 5000) -> float:
    """The supervised step as a pure-Python loop on floats; returns the final y error [m]."""
    arm, config = TwoLinkArm(), Supervision()
    controller = OperationalController(arm, ("y",), Step([TARGET]), triple_pole_gains(10.0))
    form, plant = controller.compiled_form(), make_plant(arm).compiled_form()
    A, B, k, L, D1, D2 = form.constants
    pA, pB, pk, _, pD1, pD2 = plant.constants
    sx, sy, sr, e0, e1 = form.row
    Kp, Kv, Ki = form.gains
    limit, effort, h, substeps = form.limit, arm.limits.effort[0], DT / plant.substeps, plant.substeps
    window, half = round(config.model_window / DT), 0.5 * DT * DT
    phi, psi = (float(v) for v in seed_start(arm))
    dphi = dpsi = integral = saturated = a0 = a1 = 0.0
    previous, cross, since, prediction = None, math.nan, 0, None
    Q, TAU = [], []
    for _ in range(samples):
        # the supervisor's reading checks (ideal sensing: the reading is the state)
        if previous is not None:
            p0, p1, w0, w1 = previous
            if (abs(phi - (p0 + DT * w0 + half * a0)) > config.step_tolerance
                    or abs(psi - (p1 + DT * w1 + half * a1)) > config.step_tolerance):
                raise RuntimeError("jump")
        if prediction is None or since >= window:
            prediction, start, since = [phi, psi, dphi, dpsi], (phi, psi), 0
        elif (abs(phi - prediction[0]) > config.model_tolerance + config.model_relative * abs(prediction[0] - start[0])
              or abs(psi - prediction[1]) > config.model_tolerance + config.model_relative * abs(prediction[1] - start[1])):
            raise RuntimeError("model mismatch")
        previous = (phi, psi, dphi, dpsi)
        # the law (eq. 14) with PID on the controlled coordinate
        value, rate = coordinate_of(L, sx, sy, sr, e0, e1, phi, psi, dphi, dpsi)
        error = TARGET - value
        tau, _, _, measure = direct_form_of(A, B, k, L, D1, D2, sx, sy, sr, e0, e1, phi, psi, dphi, dpsi,
                                            Kp * error - Kv * rate + Ki * integral, form.zero_row)
        clipped = max(-limit, min(limit, tau))
        if clipped == tau:
            integral += error * DT
        tau = clipped
        # the supervisor's command checks and the model's sample
        if abs(tau) >= effort * (1.0 - 1e-9):
            saturated += DT
            if saturated > config.saturation_time:
                raise RuntimeError("torque saturated")
        else:
            saturated = 0.0
        if math.isfinite(cross) and cross * measure < 0.0:
            raise RuntimeError("singular point crossed")
        cross = measure
        a0, a1 = accelerations_of(A, B, k, D1, D2, psi, dphi, dpsi, min(max(tau, -effort), effort), 0.0, False)
        prediction[2] += a0 * DT
        prediction[3] += a1 * DT
        prediction[0] += DT * prediction[2]
        prediction[1] += DT * prediction[3]
        since += 1
        # the plant: RK4 substeps of the seed arm
        phi, psi, dphi, dpsi = advance_of(pA, pB, pk, pD1, pD2, phi, psi, dphi, dpsi, min(max(tau, -effort), effort),
                                          h, substeps, False, plant.coulomb, plant.smoothing)
        Q.append((phi, psi))
        TAU.append(tau)
    return L * (math.sin(phi) + math.sin(phi + psi)) - TARGET


def compiled_supervised(samples: int = 5000) -> float:
    arm = TwoLinkArm()
    controller = OperationalController(arm, ("y",), Step([TARGET]), triple_pole_gains(10.0))
    result = simulate(make_plant(arm), [Phase(samples * DT, controller, (False,))], seed_start(arm), compiled=True)
    assert result.stopped is None and len(result.t) == samples + 1
    return float(result.coordinates["y"][-1]) - TARGET


def python_supervised(samples: int = 5000) -> float:
    arm = TwoLinkArm()
    controller = OperationalController(arm, ("y",), Step([TARGET]), triple_pole_gains(10.0))
    result = simulate(make_plant(arm), [Phase(samples * DT, controller, (False,))], seed_start(arm), compiled=False)
    return float(result.coordinates["y"][-1]) - TARGET


def best_of(function, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


if __name__ == "__main__":
    compiled_supervised()  # numba: compile or load the cache
    errors = tuned_loop(), compiled_supervised(), python_supervised()
    assert max(errors) - min(errors) < 1e-9, errors  # the same run: the same final error
    for _ in range(2):  # two rounds, each side by side
        tuned = best_of(tuned_loop)
        compiled = best_of(compiled_supervised)
        python = best_of(python_supervised)
        print(f"seed arm, supervised 10 s loop (5,000 samples): compiled {compiled * 1e3:.2f} ms, tuned pure-Python "
              f"loop {tuned * 1e3:.1f} ms, simulate's Python loop {python * 1e3:.1f} ms -> compiled/tuned "
              f"{compiled / tuned:.3f} (target <= 0.2), Python loop/tuned {python / tuned:.2f}")
    spec = SweepSpec("step", {"payload": (0.0, 0.5), "mass-scale": (0.9, 1.1)}, runs=1000, seed=3,
                     settings={"controlled": "y", "realistic": True, "supervised": True})
    start = time.perf_counter()
    table = sweep(spec, engine="threads")
    swept = time.perf_counter() - start
    assert len(table) == 1000
    one = best_of(lambda: tuned_loop(1500), repeat=5)  # a 3 s step, as the sweep's runs
    print(f"1,000 supervised realistic y-step runs (3 s each): threads {swept:.2f} s, 1,000 tuned pure-Python runs "
          f"{1000 * one:.1f} s (one timed, best of 5) -> {swept / (1000 * one):.3f} (target <= 0.25)")
