"""Robustness to model error: the seed's step with the plant differing from the controller's model."""

from __future__ import annotations

import csv
import dataclasses
import pathlib

from .. import _checks
from .._atomic import atomic_path
from .._defaults import STEP_TARGETS
from ..errors import ConfigurationError
from .scenarios import IDEAL, VARIANTS
from .sweep import SweepSpec, sweep


@dataclasses.dataclass(frozen=True)
class RobustnessRow:
    """One plant of the sweep and how the step went on it (SI units).

    ``extra_transient`` is the largest deviation of the controlled coordinate from the exact-model
    response; ``compensating_deviation`` that of the compensating coordinate from its pre-simulation.

    Attributes
    ----------
    payload : float
        Unmodelled tip mass [kg].
    scale : float
        Plant masses, inertia and friction times this.
    stopped : bool
        Whether the run stopped early.
    final_error, settling_time, overshoot, max_abs_torque : float
        Step figures [m, s, m, N m].
    extra_transient, compensating_deviation : float
        [m].
    """

    payload: float
    scale: float
    stopped: bool
    final_error: float
    settling_time: float
    overshoot: float
    max_abs_torque: float
    extra_transient: float
    compensating_deviation: float


def robustness_sweep(controlled: str = "y", target: float | None = None, *, payloads=(0.0, 0.25, 0.5, 1.0),
                     scales=(0.8, 1.0, 1.2), duration: float = 3.0, variant=None, lam: float = 10.0,
                     progress=None) -> list[RobustnessRow]:
    """Run the step of ``controlled`` for every (payload, scale) plant; the controller keeps Table 1.

    ``progress(done, total)`` is called after each run.

    Parameters
    ----------
    controlled : {"x", "y"}
    target : float, optional
        Set-point [m] (default the seed's step).
    payloads : sequence of float
        [kg].
    scales : sequence of float
    duration : float
        [s].
    variant : Variant, optional
        One of :data:`~passivearm.experiments.scenarios.VARIANTS` (default ideal); the hardware
        scenario takes the Python loop (a process pool from 16 runs), the others a compiled engine.
    lam : float
        [1/s].
    progress : callable, optional

    Returns
    -------
    list of RobustnessRow
    """
    if controlled not in ("y", "x"):
        raise ConfigurationError(f"controlled must be 'y' or 'x', got {controlled!r}")
    duration = _checks.finite_scalar(duration, "duration", positive=True)
    lam = _checks.finite_scalar(lam, "lam", positive=True)
    target = _checks.optional_scalar(target, "target")
    payloads = tuple(_checks.real_array(payloads, "payloads", ndim=1).tolist())
    scales = tuple(_checks.real_array(scales, "scales", ndim=1).tolist())

    target = STEP_TARGETS.get(controlled, STEP_TARGETS["x"]) if target is None else target
    variant = variant or IDEAL
    if VARIANTS.get(variant.name) is not variant:
        raise ConfigurationError(f"robustness_sweep runs one of the named variants {list(VARIANTS)}, "
                                 f"not a modified {variant.name!r}")
    # One grid sweep over (mass scale, payload): the sweep machinery's engines and rows.
    spec = SweepSpec("step", {"mass-scale": tuple(scales), "payload": tuple(payloads)}, grid=True,
                     settings={"controlled": controlled, "target": float(target), "duration": float(duration),
                               "lam": float(lam), "variant": variant.name})
    table = sweep(spec, progress=progress)
    nan = float("nan")
    return [RobustnessRow(float(r["payload"]), float(r["mass-scale"]), bool(r["stopped"]),
                          *(nan if r["stopped"] else float(r[k]) for k in ("final_error", "settling_time", "overshoot",
                                                                            "max_abs_torque", "extra_transient",
                                                                            "compensating_deviation")))
            for r in table.to_dict("records")]


def robustness_table(rows) -> list[str]:
    """The sweep as a text table for people: per plant, the final error, the overshoot, the extra
    transient against the model's response and the compensating coordinate's deviation, in mm.

    Parameters
    ----------
    rows : list of RobustnessRow

    Returns
    -------
    list of str
    """
    try:
        if isinstance(rows, (str, bytes)) or not all(isinstance(row, RobustnessRow) for row in rows):
            raise TypeError
    except TypeError:
        raise TypeError("rows must be RobustnessRow entries (robustness_sweep's)") from None
    lines = [f"{'scale':>6} {'payload':>8} {'final error':>12} {'overshoot':>10} {'extra transient':>16} "
             f"{'compensating':>13}"]
    for r in rows:
        state = "STOPPED" if r.stopped else f"{r.final_error * 1e3:10.4g}mm"
        lines.append(f"{r.scale:6.2f} {r.payload:8.2f} {state:>12} {r.overshoot * 1e3:8.3f}mm "
                     f"{r.extra_transient * 1e3:14.3f}mm {r.compensating_deviation * 1e3:11.3f}mm")
    return lines


def write_robustness_csv(rows, path) -> pathlib.Path:
    """The sweep as CSV (atomically).

    Parameters
    ----------
    rows : sequence of RobustnessRow
    path : str or pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    if isinstance(rows, (str, bytes)) or not all(isinstance(row, RobustnessRow) for row in rows):
        raise TypeError("rows must be RobustnessRow entries (robustness_sweep's)")
    path = pathlib.Path(path)
    fields = [f.name for f in dataclasses.fields(RobustnessRow)]
    with atomic_path(path) as temporary:
        with open(temporary, "w", newline="") as stream:
            writer = csv.writer(stream)
            writer.writerow(fields)
            for row in rows:
                writer.writerow([getattr(row, f) for f in fields])
    return path


def write_robustness(rows, out, *, controlled: str) -> list:
    """Write the sweep into the folder ``out``: ``robustness.csv`` and ``robustness.png``.

    Parameters
    ----------
    rows : sequence of RobustnessRow
    out : str or pathlib.Path
        An existing folder.
    controlled : str
        The controlled coordinate, for the figure.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from ..viz import robustness_figure, save

    out = pathlib.Path(out)
    return [write_robustness_csv(rows, out / "robustness.csv"),
            save(robustness_figure(rows, controlled=controlled), out / "robustness.png")]
