"""Figures for people: time responses (reference dotted, response solid, as in the seed) and stick diagrams."""

from __future__ import annotations

import pathlib

import matplotlib.pyplot as plt
import numpy as np

from .. import _checks
from .._atomic import atomic_path
from ..errors import ConfigurationError
from ..sim.response import mark_phases as _mark_phases
from ..sim.response import plot_response as plot_response

#: The longest interval between drawn postures [s] (a day).
MAX_EVERY = 86400.0
_TEXT = ("title", "unit", "overlay_label", "controlled", "compensating", "metric")
_OPTIONAL_NUMBERS = ("guard", "target", "paper_std", "paper_error")


def _inputs(**given) -> None:
    """TypeError or ConfigurationError for a figure's arguments, by their names: a result must be
    a SimulationResult, an arm an Arm, a title text, a number a real number (see the figures)."""
    from ..analysis.singularity import JointSingularityMap, SingularityMap
    from ..plan.ptp import PTPPlan

    kinds = {"smap": SingularityMap, "jmap": JointSingularityMap, "plan": PTPPlan}
    for name, value in given.items():
        if name == "result" and not (callable(getattr(value, "coordinate", None)) and hasattr(value, "t")):
            raise TypeError(f"result must be a SimulationResult, got {type(value).__name__}")
        if name == "arm":
            _checks.arm(value)
        if name in kinds:
            _checks.instance(value, kinds[name], name)
        if name in _TEXT and not isinstance(value, str):
            raise TypeError(f"{name} must be text, got {value!r}")
        if name in _OPTIONAL_NUMBERS:
            _checks.optional_scalar(value, name)
        if name == "every" and not _checks.finite_scalar(value, name, positive=True) <= MAX_EVERY:
            raise ConfigurationError(f"every must be at most {MAX_EVERY:g} s, got {value}")
        if name == "scale":
            _checks.finite_scalar(value, name, positive=True)


def _finish(axes, result):
    """Grid and phase marks on every panel."""
    for ax in axes:
        ax.grid(True, alpha=0.3)
        _mark_phases(ax, result)


def step_figure(result, controlled: str, compensating: str, *, title: str, target: float | None = None,
                overlay=None, overlay_label: str = ""):
    """Three panels: controlled coordinate vs reference, compensating coordinate, torque.

    Parameters
    ----------
    result : SimulationResult
        The run.
    controlled, compensating : str
        The coordinates.
    title : str
        Figure title.
    target : float, optional
        The set-point, drawn [m].
    overlay : SimulationResult, optional
        A second run drawn thin (e.g. the exact-model response).
    overlay_label : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(result=result, controlled=controlled, compensating=compensating, title=title, target=target)
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 7.2), sharex=True, constrained_layout=True)
    ax = axes[0]
    ax.plot(result.t, result.coordinate(controlled), lw=1.6, label=f"{controlled} (response)")
    if controlled in result.reference:
        ax.plot(result.t, result.reference[controlled], "k:", lw=1.6, label=f"{controlled} reference")
    if overlay is not None:
        ax.plot(overlay.t, overlay.coordinate(controlled), lw=1.0, alpha=0.8, label=f"{controlled} {overlay_label}")
    ax.set_ylabel(f"controlled {controlled} [m]")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="best")
    ax = axes[1]
    ax.plot(result.t, result.coordinate(compensating), lw=1.4, color="tab:green", label=f"{compensating} (compensating)")
    if overlay is not None:
        ax.plot(overlay.t, overlay.coordinate(compensating), lw=1.0, ls="--", color="tab:olive",
                label=f"{compensating} {overlay_label}")
    ax.set_ylabel(f"compensating {compensating} [m]")
    ax.legend(fontsize=8, loc="best")
    ax = axes[2]
    for i, joint in enumerate(result.active):
        ax.plot(result.t, result.tau[:, i], lw=1.2, label=f"torque {result.joints[joint]}")
    ax.set_ylabel("torque [N m]")
    ax.set_xlabel("time t [s]")
    ax.legend(fontsize=8, loc="best")
    _finish(axes, result)
    return fig


def stick_diagram(arm, result, *, every: float = 0.1, ax=None, title: str = ""):
    """The arm's links drawn every ``every`` seconds (the seed's Figs. 2 and 7), coloured by time.

    Parameters
    ----------
    arm : Arm
    result : SimulationResult
        The run.
    every : float
        Time between drawings [s].
    ax : matplotlib.axes.Axes, optional
    title : str
        Figure title.

    Returns
    -------
    matplotlib.axes.Axes
    """
    _inputs(arm=arm, result=result, every=every, title=title)
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 5.5), constrained_layout=True)
    step = max(1, int(round(every / result.dt)))
    indices = list(range(0, len(result.t), step))
    if indices[-1] != len(result.t) - 1:
        indices.append(len(result.t) - 1)
    colours = plt.cm.viridis(np.linspace(0.0, 1.0, len(indices)))
    for colour, k in zip(colours, indices):
        points = _joint_points(arm, result.q[k])
        ax.plot(points[:, 0], points[:, 1], "-o", color=colour, lw=1.2, ms=2.5, alpha=0.9)
    tip_x, tip_y = result.coordinates["x"], result.coordinates["y"]
    ax.plot(tip_x, tip_y, color="tab:red", lw=1.0, label="tip path")
    ax.plot([0], [0], "ks", ms=6, label="base (joint 1)")
    sm = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(result.t[0], result.t[-1]))
    plt.colorbar(sm, ax=ax, label="time t [s]", shrink=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    if title:
        ax.set_title(title)
    return ax


def _joint_points(arm, q) -> np.ndarray:
    """Base, joints and tip of the arm in the x-y plane [m], shape (k, 2)."""
    return arm.joint_positions(q)[:, :2]


_AXIS_NAMES = ("x", "y", "z")
#: A drawing is planar when the arm's points spread less than this [m] along one base axis.
PLANAR_SPREAD = 1e-6


def arm_figure(arm, result, *, every: float = 0.1, title: str = ""):
    """The arm drawn every ``every`` seconds, coloured by time, with the tip path.

    A planar motion (all joints and the tip within ``PLANAR_SPREAD`` of a plane x = c, y = c or
    z = c) is drawn in that plane; any other in 3D, with equal scales on the three axes.

    Parameters
    ----------
    arm : Arm
    result : SimulationResult
        The run.
    every : float
        Time between drawings [s].
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(arm=arm, result=result, every=every, title=title)
    step = max(1, int(round(every / result.dt)))
    indices = list(range(0, len(result.t), step))
    if indices[-1] != len(result.t) - 1:
        indices.append(len(result.t) - 1)
    frames = [arm.joint_positions(result.q[k]) for k in indices]
    tip = np.array([arm.tip_position(q) for q in result.q])
    everything = np.vstack(frames + [tip])
    spread = np.ptp(everything, axis=0)
    flat = [axis for axis in range(3) if spread[axis] < PLANAR_SPREAD]
    colours = plt.cm.viridis(np.linspace(0.0, 1.0, len(indices)))
    norm = plt.Normalize(result.t[0], result.t[-1])
    passive_points = [1 + j for j in result.passive]  # row of each passive joint in joint_positions
    if flat:
        a, b = [axis for axis in range(3) if axis != flat[0]]
        fig, ax = plt.subplots(figsize=(5.8, 5.6), constrained_layout=True)
        for colour, points in zip(colours, frames):
            ax.plot(points[:, a], points[:, b], "-o", color=colour, lw=1.2, ms=2.5, alpha=0.9)
        ax.plot(tip[:, a], tip[:, b], color="tab:red", lw=1.0, label="tip path")
        last = frames[-1]
        rows = [r for r in passive_points if r < len(last) - 1]
        ax.plot(last[rows, a], last[rows, b], "o", mfc="none", mec="tab:red", ms=9, label="passive joint (end)")
        ax.plot([0], [0], "ks", ms=6, label="base")
        ax.set_aspect("equal")
        ax.set_xlabel(f"{_AXIS_NAMES[a]} [m]")
        ax.set_ylabel(f"{_AXIS_NAMES[b]} [m]")
        ax.grid(True, alpha=0.3)
    else:
        fig = plt.figure(figsize=(6.4, 6.0), constrained_layout=True)
        ax = fig.add_subplot(projection="3d")
        for colour, points in zip(colours, frames):
            ax.plot(points[:, 0], points[:, 1], points[:, 2], "-o", color=colour, lw=1.2, ms=2.5, alpha=0.9)
        ax.plot(tip[:, 0], tip[:, 1], tip[:, 2], color="tab:red", lw=1.2, label="tip path")
        last = frames[-1]
        rows = [r for r in passive_points if r < len(last) - 1]
        ax.plot(last[rows, 0], last[rows, 1], last[rows, 2], "o", mfc="none", mec="tab:red", ms=9,
                label="passive joint (end)")
        ax.plot([0], [0], [0], "ks", ms=6, label="base")
        centre = 0.5 * (everything.max(axis=0) + everything.min(axis=0))
        half = 0.5 * max(float(spread.max()), 1e-3)
        for axis, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
            setter(centre[axis] - half, centre[axis] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
    fig.colorbar(plt.cm.ScalarMappable(cmap="viridis", norm=norm), ax=ax, label="time t [s]", shrink=0.7)
    ax.legend(fontsize=8, loc="upper left")
    if title:
        ax.set_title(title)
    return fig


def run_figure(result, arm, *, title: str = "", guard: float | None = None):
    """Four panels of an n-joint run: joint angles [rad] (passive dashed), tip coordinates [m]
    with their references, torques against the effort limits [N m], and the singularity measure.

    Parameters
    ----------
    result : SimulationResult
        The run.
    arm : Arm
    title : str
        Figure title.
    guard : float, optional
        The singularity guard, drawn on the measure panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(result=result, arm=arm, title=title, guard=guard)
    rotations = [name for name in ("rx", "ry", "rz") if name in result.reference]
    panels = 5 if rotations else 4
    fig, axes = plt.subplots(panels, 1, figsize=(7.4, 11.6 if rotations else 9.6), sharex=True,
                             constrained_layout=True, gridspec_kw={"height_ratios": [3, 2] + [2] * (panels - 3) + [1.4]})
    ax = axes[0]
    for i, joint in enumerate(result.joints):
        passive = i in result.passive
        ax.plot(result.t, result.q[:, i], lw=2.2 if passive else 1.3, ls="--" if passive else "-",
                label=f"{joint} ({'passive' if passive else 'active'})")
        name = f"q:{joint}"
        if name in result.reference:
            ax.plot(result.t, result.reference[name], ls=":", lw=1.2, color=ax.lines[-1].get_color())
    ax.set_ylabel("joint angle [rad]")
    ax.legend(fontsize=7, loc="best", ncol=2)
    if title:
        ax.set_title(title)
    ax = axes[1]
    for name in ("x", "y", "z"):
        if name not in result.coordinates:
            continue
        line, = ax.plot(result.t, result.coordinates[name], lw=1.5, label=f"tip {name}")
        if name in result.reference:
            ax.plot(result.t, result.reference[name], ls=":", lw=1.5, color=line.get_color(), label=f"{name} reference")
    ax.set_ylabel("tip position [m]")
    ax.legend(fontsize=7, loc="best", ncol=3)
    if rotations:
        ax = axes[2]
        for name in rotations:
            line, = ax.plot(result.t, result.coordinate(name), lw=1.5, label=f"tip {name}")
            ax.plot(result.t, result.reference[name], ls=":", lw=1.5, color=line.get_color(), label=f"{name} reference")
        ax.set_ylabel("tip rotation\nvector [rad]")
        ax.legend(fontsize=7, loc="best", ncol=2)
    ax = axes[-2]
    effort = arm.limits.effort
    for k, joint in enumerate(result.active):
        line, = ax.plot(result.t, result.tau[:, k], lw=1.2, label=f"{result.joints[joint]}")
        if np.isfinite(effort[joint]):
            for sign in (-1, 1):
                ax.axhline(sign * effort[joint], ls=":", lw=1.0, color=line.get_color())
    ax.plot([], [], "k:", lw=1.0, label="effort limits")
    peak = float(np.max(np.abs(result.tau))) if result.tau.size else 1.0
    ax.set_ylim(-1.3 * peak - 1e-9, 1.3 * peak + 1e-9)  # limits beyond the torques stay off the panel
    ax.set_ylabel("torque [N m]")
    ax.legend(fontsize=7, loc="best", ncol=3)
    ax = axes[-1]
    ax.plot(result.t, np.abs(result.singularity), color="tab:purple", lw=1.2, label="|singularity measure|")
    if guard is not None:
        ax.axhline(guard, color="tab:red", ls="--", lw=1.0, label=f"guard {guard:g}")
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("|measure|")
    ax.set_xlabel("time t [s]")
    ax.legend(fontsize=7, loc="best")
    _finish(axes, result)
    return fig


def save(fig, path) -> pathlib.Path:
    """Write a figure atomically (temporary name, then rename) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or pathlib.Path
        PNG (or any format matplotlib writes, by suffix).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    try:
        with atomic_path(path) as temporary:
            fig.savefig(temporary, dpi=110)
    finally:
        plt.close(fig)
    return pathlib.Path(path)


def ptp_figure(result, plan, *, title: str = "point-to-point positioning"):
    """Joint angles against their goals with the three periods marked, and the brake state.

    Parameters
    ----------
    result : SimulationResult
        The run.
    plan : PTPPlan
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(result=result, plan=plan, title=title)
    many = len(result.joints) > 2
    fig, axes = plt.subplots(2, 1, figsize=(8.4 if many else 7.0, 5.6), sharex=True, constrained_layout=True,
                             gridspec_kw={"height_ratios": [3, 1]})
    ax = axes[0]
    for i, joint in enumerate(result.joints):
        passive = i in result.passive
        line, = ax.plot(result.t, result.q[:, i], lw=2.2 if passive else 1.6, ls="--" if passive and many else "-",
                        label=f"{joint} ({'passive' if passive else 'active'})")
        ax.axhline(plan.goal[i], ls=":", lw=1.4, color=line.get_color(), label=None if many else f"{joint} goal")
    if many:
        ax.plot([], [], "k:", lw=1.4, label="goals (dotted)")
    ax.set_ylabel("joint angle [rad]")
    ax.set_title(title)
    if many:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    else:
        ax.legend(fontsize=8, loc="best")
    ax = axes[1]
    for k, joint in enumerate(result.passive):
        ax.step(result.t, result.brakes[:, k].astype(float) + 0.02 * k, where="post", label=f"brake {result.joints[joint]}")
    ax.set_yticks([0, 1], ["off", "on"])
    ax.set_ylabel("brake")
    ax.set_xlabel("time t [s]")
    ax.legend(fontsize=8, loc="center right")
    _finish(axes, result)
    return fig


def repeatability_figure(errors, *, paper_std: float | None = None, paper_error: float | None = None,
                         title: str = "repeatability of the passive joint"):
    """Histogram of the final passive joint errors of many runs [rad], with the seed's figures.

    Parameters
    ----------
    errors : (N,) or (N, k) array_like
        Final passive errors [rad].
    paper_std, paper_error : float, optional
        The seed's figures [rad], drawn for comparison.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(paper_std=paper_std, paper_error=paper_error, title=title)
    errors = _checks.real_array(errors, "errors")
    if not errors.size or not 1 <= errors.ndim <= 2:
        raise ConfigurationError(f"errors must be one or more final errors (N,) or (N, k), got shape {errors.shape}")
    errors = np.asarray(errors, dtype=float).ravel()
    fig, ax = plt.subplots(figsize=(6.4, 3.8), constrained_layout=True)
    ax.hist(errors * 1e3, bins=min(30, max(5, errors.size // 4)), color="tab:blue", alpha=0.8,
            label=f"{errors.size} runs: std {np.std(errors):.2e} rad, max |error| {np.max(np.abs(errors)):.2e} rad")
    if paper_error is not None:
        for sign in (-1, 1):
            ax.axvline(sign * paper_error * 1e3, color="tab:red", ls="--", lw=1.2,
                       label=f"seed: |error| < {paper_error:g} rad" if sign > 0 else None)
    if paper_std is not None:
        # The seed's spread, drawn around our mean so that the two spreads compare at a glance.
        centre = float(np.mean(errors))
        ax.axvspan((centre - paper_std) * 1e3, (centre + paper_std) * 1e3, color="tab:orange", alpha=0.25,
                   label=f"seed: std {paper_std:g} rad (around our mean)")
    ax.set_xlabel("final passive joint error [mrad]")
    ax.set_ylabel("runs")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="best")
    ax.grid(True, alpha=0.3)
    return fig


def hardware_figure(steps: dict, paper: dict, *, title: str = "step errors as the encoders see them"):
    """Per step, the encoder-measured error of every run of each sensing chain, with the seed's
    hardware figure: how far each prediction is from the hardware, at a glance.

    Parameters
    ----------
    steps : dict
        ``metrics.json``'s step entries by name (``step_y``, ...): their ``realistic_spread``,
        ``observer_spread`` and ``hardware`` entries with the per-run values.
    paper : dict
        The seed's hardware figure per step name [m].
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(title=title)
    if not isinstance(steps, dict) or not all(isinstance(entry, dict) for entry in steps.values()):
        raise TypeError("steps must map step names to metrics.json entries (dicts)")
    if not isinstance(paper, dict):
        raise TypeError("paper must map step names to the seed's figures [m]")
    for name, value in paper.items():
        _checks.finite_scalar(value, f"paper[{name!r}]")
    chains = (("realistic", "tab:blue", lambda e: (e.get("realistic_spread") or {}).get("measured_error")),
              ("realistic + observer", "tab:green", lambda e: (e.get("observer_spread") or {}).get("measured_error")),
              ("hardware scenario", "tab:purple", lambda e: {"values": (e.get("hardware") or {}).get("measured_errors")}))
    labels = {"step_y": "y step", "step_x": "x step", "step_y_payload": "y step, 0.5 kg", "step_x_payload": "x step, 0.5 kg"}
    fig, ax = plt.subplots(figsize=(8.4, 4.8), constrained_layout=True)
    rng = np.random.default_rng(0)  # horizontal jitter only, so that equal values stay visible
    for i, (name, entry) in enumerate(steps.items()):
        for j, (chain, colour, pick) in enumerate(chains):
            values = np.asarray((pick(entry) or {}).get("values") or [], dtype=float) * 1e3
            x = i + (j - 1) * 0.22 + rng.uniform(-0.05, 0.05, values.size)
            ax.scatter(x, np.maximum(values, 1e-5), s=14, color=colour, alpha=0.75, label=chain if i == 0 else None)
            if values.size:
                ax.hlines(np.median(values), i + (j - 1) * 0.22 - 0.09, i + (j - 1) * 0.22 + 0.09, color=colour, lw=2)
        if name in paper:
            ax.hlines(paper[name] * 1e3, i - 0.4, i + 0.4, color="tab:red", lw=2.2, ls="--",
                      label="seed (hardware)" if i == 0 else None)
    ax.set_xticks(range(len(steps)), [labels.get(name, name) for name in steps])
    ax.set_yscale("log")
    ax.set_ylabel("error after convergence, encoder-measured [mm]")
    ax.set_title(title + " (dots: runs; bars: medians)")
    ax.grid(True, axis="y", alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=4, frameon=False)
    return fig


def singularity_figure(smap, *, start=None, title: str = "dynamic singular points (seed Fig. 8)"):
    """|singularity measure| of y and x control over the workspace, singular curves in black;
    the other coordinate's singular curves dashed, to show that they alternate.

    Parameters
    ----------
    smap : SingularityMap
    start : (2,) sequence of float, optional
        A start posture to mark [m].
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(smap=smap, title=title)
    if start is not None:
        start = _checks.vector(start, 2, "start")
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.0), constrained_layout=True)
    X, Y = np.meshgrid(smap.x, smap.y)
    for ax, name in zip(axes, ("y", "x")):
        other = "x" if name == "y" else "y"
        values = np.abs(smap.measure[name])
        image = ax.pcolormesh(X, Y, values, cmap="magma", vmin=0.0, vmax=1.0, shading="auto")
        ax.contour(X, Y, smap.measure[name], levels=[0.0], colors="cyan", linewidths=2.0)
        ax.contour(X, Y, smap.measure[other], levels=[0.0], colors="white", linewidths=1.0, linestyles="--")
        theta = np.linspace(0, 2 * np.pi, 400)
        reach = smap.x[-1]
        ax.plot(reach * np.cos(theta), reach * np.sin(theta), color="0.5", lw=0.8)
        if start is not None:
            ax.plot(*start, "o", color="lime", ms=6, label="start x = 0.4 m, y = 0")
        ax.plot([], [], color="cyan", lw=2, label=f"singular for {name} control")
        ax.plot([], [], color="white", ls="--", lw=1, label=f"singular for {other} control")
        ax.set_aspect("equal")
        ax.set_xlabel("tip x [m]")
        ax.set_ylabel("tip y [m]")
        ax.set_title(f"({'a' if name == 'y' else 'b'}) controlled coordinate: {name} (elbow {smap.elbow})")
        ax.legend(fontsize=8, loc="lower left", facecolor="0.85")
        fig.colorbar(image, ax=ax, shrink=0.8, label="|singularity measure| (0 = singular)")
    fig.suptitle(title)
    return fig


def operation_count_figure(table, *, title: str = "multiplications of the coupling law"):
    """Multiplication counts against n: the seed's formula, the literal eq. (14), the direct form.

    Parameters
    ----------
    table : sequence of dict
        Rows with ``n``, ``seed_formula``, ``literal_eq14`` and ``direct_form`` (as ``metrics.json`` holds them).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    n = [row["n"] for row in table]
    ax.plot(n, [row["seed_formula"] for row in table], "o-", label="seed's formula for eq. (14)")
    ax.plot(n, [row["literal_eq14"] for row in table], "s--", label="eq. (14) as transcribed (our count)")
    ax.plot(n, [row["direct_form"] for row in table], "^-", label="direct form (LU of [M_P; J_C])")
    ax.set_xlabel("joints n (r = ceil(n / 2) actuators)")
    ax.set_ylabel("multiplications per control step")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def joint_singularity_figure(jmap, *, title: str = ""):
    """|singularity measure| over two joints, singular curves (measure 0) in cyan.

    Parameters
    ----------
    jmap : JointSingularityMap
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(jmap=jmap, title=title)
    fig, ax = plt.subplots(figsize=(6.4, 5.2), constrained_layout=True)
    A, B = np.meshgrid(*jmap.values)
    image = ax.pcolormesh(A, B, np.abs(jmap.measure), cmap="magma", shading="auto",
                          vmin=0.0, vmax=float(np.nanmax(np.abs(jmap.measure))))
    ax.contour(A, B, jmap.measure, levels=[0.0], colors="cyan", linewidths=1.8)
    ax.plot([], [], color="cyan", lw=1.8, label="dynamic singular points")
    ax.set_xlabel(f"{jmap.joints[0]} [rad]")
    ax.set_ylabel(f"{jmap.joints[1]} [rad]")
    ax.set_title(title or f"controlled {', '.join(jmap.controlled)}: |singularity measure|")
    ax.legend(fontsize=8, loc="lower left", facecolor="0.85")
    fig.colorbar(image, ax=ax, label="|singularity measure| (0 = singular)")
    return fig


def animate(arm, result, path, *, fps: int = 15, title: str = "") -> pathlib.Path:
    """An animated GIF of the arm's motion (x-y plane), the passive joints red while braked.

    Written atomically; frames every 1/fps s of the run.

    Parameters
    ----------
    arm : Arm
    result : SimulationResult
        The run.
    path : str or pathlib.Path
        The GIF to write.
    fps : int
        Frames per second.
    title : str
        Figure title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    _inputs(arm=arm, result=result, title=title)
    fps = _checks.integer(fps, "fps", low=1)
    from matplotlib.animation import FuncAnimation, PillowWriter

    step = max(1, int(round(1.0 / (fps * result.dt))))
    frames = list(range(0, len(result.t), step))
    fig, ax = plt.subplots(figsize=(4.8, 4.8))  # laid out once below: a layout engine per frame is slow
    points = [_joint_points(arm, q) for q in result.q[frames]]
    reach = max(float(np.max(np.abs(p))) for p in points) * 1.1 + 1e-9
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.plot(result.coordinates["x"], result.coordinates["y"], color="0.75", lw=1.0, label="tip path")
    links, = ax.plot([], [], "-o", lw=3, ms=6, color="tab:blue", label="arm")
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    if title:
        ax.set_title(title)
    fig.tight_layout()

    def draw(i):
        k = frames[i]
        p = points[i]
        links.set_data(p[:, 0], p[:, 1])
        braked = bool(result.brakes[k].all()) if result.brakes.size else False
        links.set_color("tab:red" if braked else "tab:blue")
        label.set_text(f"t = {result.t[k]:.2f} s, brakes {'on' if braked else 'off'}")
        return links, label

    animation = FuncAnimation(fig, draw, frames=len(frames), blit=True)
    try:
        with atomic_path(path) as temporary:
            animation.save(temporary, writer=PillowWriter(fps=fps))
    finally:
        plt.close(fig)
    return pathlib.Path(path)


def robustness_figure(rows, *, controlled: str):
    """Final error and extra transient against the payload, one line per mass scale.

    Parameters
    ----------
    rows : sequence of RobustnessRow
    controlled : str
        The step's coordinate (for the labels).

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(controlled=controlled)
    if controlled not in ("x", "y"):
        raise ConfigurationError(f"controlled must be 'x' or 'y', got {controlled!r}")
    if isinstance(rows, (str, bytes)) or not all(hasattr(row, "payload") and hasattr(row, "scale") for row in rows):
        raise TypeError("rows must be RobustnessRow entries (robustness_sweep's)")
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0), constrained_layout=True)
    for scale in sorted({r.scale for r in rows}):
        subset = sorted((r for r in rows if r.scale == scale), key=lambda r: r.payload)
        payload = [r.payload for r in subset]
        axes[0].semilogy(payload, [max(r.final_error, 1e-12) for r in subset], "o-", label=f"plant masses x{scale:g}")
        axes[1].plot(payload, [r.extra_transient * 1e3 for r in subset], "o-", label=f"plant masses x{scale:g}")
    axes[0].set_ylabel(f"final error of {controlled} [m]")
    axes[1].set_ylabel(f"extra transient of {controlled} [mm]")
    axes[1].set_title("largest deviation from the exact-model response", fontsize=10)
    axes[0].set_title("mean error over the last 0.5 s", fontsize=10)
    for ax in axes:
        ax.set_xlabel("unmodelled tip payload [kg]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"step of {controlled} on plants that differ from the controller's model (Table 1)")
    return fig


def sweep_figure(table, metric: str, *, parameters=(), scale: float = 1.0, unit: str = "", title: str = "",
                 labels=None):
    """A sweep at a glance: the distribution of one metric, and the metric over the varied parameters.

    Left: histogram of the runs that finished, with the median and the 10th and 90th percentiles.
    Right: the metric over the first two varied parameters (a scatter coloured by the metric), or
    against the one varied parameter; runs that stopped early are red crosses.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per run, with ``metric``, ``stopped`` and the columns of ``parameters``.
    metric : str
        The column shown.
    parameters : sequence of str
        The varied parameters (at most the first two are drawn).
    scale : float
        Factor from the column's SI unit to the unit shown (1e3 for mm).
    unit : str
        The unit shown, e.g. ``"mm"``.
    title : str
        Figure title.
    labels : dict of str to str, optional
        Axis labels of the parameters, with their units (default the names).

    Returns
    -------
    matplotlib.figure.Figure
    """
    _inputs(metric=metric, scale=scale, unit=unit, title=title)
    if not hasattr(table, "columns"):
        raise TypeError(f"table must be a sweep's pandas DataFrame, got {type(table).__name__}")
    parameters = (parameters,) if isinstance(parameters, str) else tuple(parameters)
    missing = [name for name in (metric, "stopped", *parameters) if name not in table.columns]
    if missing:
        raise ConfigurationError(f"the table has no column {missing[0]!r}; it has {list(table.columns)}")
    labels = dict(labels or {})
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2), constrained_layout=True)
    finished = table[(table["stopped"] == "") & np.isfinite(table[metric])]
    failed = table[table["stopped"] != ""]
    values = finished[metric].to_numpy() * scale
    label = f"{metric.replace('_', ' ')} [{unit}]" if unit else metric.replace("_", " ")
    ax = axes[0]
    if values.size:
        ax.hist(values, bins=min(40, max(5, values.size // 5)), color="tab:blue", alpha=0.8,
                label=f"{values.size} runs finished")
        p10, median, p90 = np.percentile(values, [10, 50, 90])
        ax.axvline(median, color="k", label=f"median {median:.3g} {unit}")
        ax.axvline(p10, color="k", ls="--", lw=0.8, label=f"10 % / 90 %: {p10:.3g} / {p90:.3g} {unit}")
        ax.axvline(p90, color="k", ls="--", lw=0.8)
    ax.set_xlabel(label)
    ax.set_ylabel("runs")
    ax.set_title(f"{len(table)} runs, {len(failed)} stopped early", fontsize=10)
    if values.size:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no run finished", transform=ax.transAxes, ha="center", va="center")
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    names = list(parameters)[:2]
    if len(names) == 2:
        points = ax.scatter(finished[names[0]], finished[names[1]], c=values, cmap="viridis", s=14)
        fig.colorbar(points, ax=ax, label=label)
        if len(failed):
            ax.plot(failed[names[0]], failed[names[1]], "rx", label="stopped early")
        ax.set_xlabel(labels.get(names[0], names[0]))
        ax.set_ylabel(labels.get(names[1], names[1]))
    elif len(names) == 1:
        ax.plot(finished[names[0]], values, ".", color="tab:blue", label="finished")
        if len(failed):
            ax.plot(failed[names[0]], np.zeros(len(failed)), "rx", label="stopped early (drawn at 0)")
        ax.set_xlabel(labels.get(names[0], names[0]))
        ax.set_ylabel(label)
    else:
        ax.plot(finished["run"], values, ".", color="tab:blue", label="finished")
        ax.set_xlabel("run")
        ax.set_ylabel(label)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig
