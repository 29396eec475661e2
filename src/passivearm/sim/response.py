"""A run's response drawn: what :meth:`SimulationResult.plot` and :mod:`passivearm.viz`'s figures
share (the time axis, the phases marked). matplotlib is imported when a figure is drawn."""

from __future__ import annotations

_UNITS = {"x": "m", "y": "m", "z": "m"}
#: Phase labels longer than this are shortened to their part before the first colon on plots.
_LABEL_CHARACTERS = 32


def unit_of(name: str) -> str:
    """The unit of a coordinate: m for the tip's position, rad otherwise."""
    return _UNITS.get(name, "rad")


def mark_phases(ax, result) -> None:
    """A dashed line and the phase's label at the start of each phase but the first."""
    for start, label in result.phases[1:]:
        ax.axvline(start, color="0.6", lw=0.8, ls="--")
        if len(label) > _LABEL_CHARACTERS:
            label = label.split(":")[0]
        note = ax.annotate(label, (start, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12),
                           textcoords="offset points", fontsize=8, color="0.4", annotation_clip=True)
        note.set_in_layout(False)  # a label never shrinks the panel


def plot_response(result, names=None, *, ax=None):
    """The controlled coordinates (solid) and their references (dotted) against time.

    Parameters
    ----------
    result : SimulationResult
        The run.
    names : sequence of str, optional
        Coordinates to draw (default the run's references).
    ax : matplotlib.axes.Axes, optional
        Where to draw (default a new figure).

    Returns
    -------
    matplotlib.axes.Axes
    """
    if not (callable(getattr(result, "coordinate", None)) and hasattr(result, "t")):
        raise TypeError(f"result must be a SimulationResult, got {type(result).__name__}")
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6.4, 3.6), constrained_layout=True)
    names = list(result.reference) if names is None else list(names)
    for name in names:
        line, = ax.plot(result.t, result.coordinate(name), lw=1.6, label=f"{name} (measured)")
        if name in result.reference:
            ax.plot(result.t, result.reference[name], ls=":", lw=1.6, color=line.get_color(), label=f"{name} reference")
    unit = unit_of(names[0]) if names else "m"
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(f"{', '.join(names)} [{unit}]")
    ax.grid(True, alpha=0.3)
    mark_phases(ax, result)
    ax.legend(loc="best", fontsize=8)
    return ax
