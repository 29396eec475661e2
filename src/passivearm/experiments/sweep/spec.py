"""What a sweep is: the scenario, the parameters that vary, the runs and their seeds."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from ... import _checks
from ...errors import ConfigurationError
from ..scenarios import VARIANTS

#: Parameters a sweep may vary, per scenario, with their unit and meaning.
PARAMETERS = {
    "payload": ("kg", "unmodelled point mass at the tip of the plant"),
    "mass-scale": ("1", "plant masses, inertia and friction times this (step)"),
    "passive-friction": ("N m", "unmodelled Coulomb friction of the passive joint"),
    "lam": ("1/s", "triple pole of the PID loops"),
    "target": ("m", "step set-point of the controlled coordinate (step)"),
    "amplitude": ("m", "height of the triangle (track)"),
}


SCENARIOS = ("step", "track", "ptp", "move")


#: Where the runs of a sweep go (the rows are the same on each).
ENGINES = ("auto", "serial", "threads", "processes", "dask")


_VALID = {"step": {"payload", "mass-scale", "passive-friction", "lam", "target"},
          "track": {"payload", "passive-friction", "lam", "amplitude"},
          "ptp": {"payload", "passive-friction", "lam"},
          "move": {"payload", "lam"}}


#: The columns every row has, after the varied parameters.
COMMON_COLUMNS = ("run", "noise_seed", "stopped", "stop_kind", "max_abs_torque", "min_abs_singularity")


METRIC_COLUMNS = {
    "step": ("final_error", "measured_error", "settling_time", "overshoot", "extra_transient", "compensating_deviation"),
    "track": ("rms_error", "measured_rms_error", "max_error"),
    "ptp": ("passive_error", "measured_passive_error", "active_error", "brakes_on"),
    "move": ("final_error",),
}


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: a scenario, its fixed settings and the parameters that vary.

    Parameters
    ----------
    scenario : {"step", "track", "ptp"}
        The seed arm's scenario.
    vary : dict of str to (float, float) or sequence of float
        Per parameter of :data:`PARAMETERS`: a range ``(low, high)`` drawn uniformly (random
        sweeps), or the list of values of a grid axis; or ``(name, values)`` pairs, each name once.
    runs : int
        Number of runs of a random sweep (a grid sweep runs every combination).
    seed : int
        The sweep's seed; run ``i`` is seeded by ``SeedSequence([seed, i])``.
    grid : bool
        True: ``vary`` holds grid axes and every combination runs once.
    settings : dict
        Fixed settings of the scenario: ``controlled`` (``"x"`` or ``"y"``), ``target`` [m],
        ``amplitude`` [m], ``duration`` [s], ``realistic`` (bool), ``variant`` (a name of
        :data:`~passivearm.experiments.scenarios.VARIANTS`, e.g. ``"hardware"``; instead of
        ``realistic``), ``engine``, ``lam`` [1/s],
        ``payload`` [kg], ``window`` (step: the final window of the errors [s], default 0.5),
        ``goal`` (ptp: ``(phi, psi)`` [rad]); for ``"move"`` (a URDF arm):
        ``urdf`` (path), ``passive``, ``tip``, ``gravity``, ``lock``, ``friction``, ``coulomb``,
        ``armature``, ``dynamics`` (as :func:`passivearm.load_urdf` takes them), ``controlled`` (list), ``to``
        (goals), ``start`` (joint positions), ``duration``, ``hold`` [s], ``guard``; ``supervised`` (bool, default False:
        step and track runs are unsupervised, which lets the compiled engine run them; the
        singularity guard, divergence and limit checks still stop a run).

    Raises
    ------
    ConfigurationError
        An unknown scenario or parameter, an empty or reversed range, or a bad count.
    """

    scenario: str
    vary: dict
    runs: int = 100
    seed: int = 0
    grid: bool = False
    settings: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.scenario not in SCENARIOS:
            raise ConfigurationError(f"unknown sweep scenario {self.scenario!r}; valid ones are {list(SCENARIOS)}")
        vary, given = {}, self.vary if isinstance(self.vary, dict) else list(self.vary)
        if len(dict(given)) != len(given):
            raise ConfigurationError("--vary names a parameter twice")
        for name, value in dict(given).items():
            if name not in _VALID[self.scenario]:
                raise ConfigurationError(f"a {self.scenario} sweep cannot vary {name!r}; it can vary "
                                         f"{sorted(_VALID[self.scenario])}")
            values = tuple(_checks.real_array(value, name, ndim=1).tolist()) if not isinstance(value, str) else ()
            if not values:
                raise ConfigurationError(f"{name}: values must be finite numbers, got {value!r}")
            if not self.grid and (len(values) != 2 or values[1] < values[0]):
                raise ConfigurationError(f"{name}: a random sweep takes a range LOW:HIGH with LOW <= HIGH, got {value!r}")
            if name in ("payload", "passive-friction") and min(values) < 0:
                raise ConfigurationError(f"{name} must be non-negative, got {value!r}")
            if name in ("mass-scale", "lam") and min(values) <= 0:
                raise ConfigurationError(f"{name} must be positive, got {value!r}")
            vary[name] = values
        object.__setattr__(self, "vary", vary)
        object.__setattr__(self, "runs", _checks.integer(self.runs, "runs", low=1))
        object.__setattr__(self, "seed", _checks.integer(self.seed, "seed", low=0))
        object.__setattr__(self, "settings", dict(self.settings))
        name = self.settings.get("variant")
        if name is not None and name not in VARIANTS:
            raise ConfigurationError(f"unknown variant {name!r}; valid ones are {list(VARIANTS)}")
        engine = self.settings.get("engine", "native")
        if engine != "native" and VARIANTS[variant_name(self.settings)].actuator.delay:
            # every run would be refused: bad input, not a sweep of refusals
            raise ConfigurationError(f"the {variant_name(self.settings)} variant's computation delay needs the native "
                                     f"engine, not {engine}")

    @property
    def total(self) -> int:
        """Number of runs: ``runs``, or the size of the grid."""
        if self.grid:
            return math.prod(len(v) for v in self.vary.values())
        return int(self.runs)

    @property
    def columns(self) -> tuple:
        """The table's columns: the varied parameters, then :data:`COMMON_COLUMNS` and the metrics."""
        return tuple(self.vary) + COMMON_COLUMNS + METRIC_COLUMNS[self.scenario]

    def parameters(self, index: int) -> tuple[dict, int]:
        """The parameters and the noise seed of run ``index``.

        Parameters
        ----------
        index : int
            0 to ``total - 1``.

        Returns
        -------
        params : dict of str to float
        noise_seed : int
        """
        rng = np.random.default_rng(np.random.SeedSequence([int(self.seed), int(index)]))
        noise_seed = int(rng.integers(2**31))
        if self.grid:
            combo = next(itertools.islice(itertools.product(*self.vary.values()), index, None))
            return dict(zip(self.vary, combo)), noise_seed
        return {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in self.vary.items()}, noise_seed

    def as_json(self) -> dict:
        """The spec as JSON-able data (what ``resume`` compares).

        Returns
        -------
        dict
        """
        return {"scenario": self.scenario, "vary": {k: list(v) for k, v in self.vary.items()}, "runs": self.runs,
                "seed": self.seed, "grid": self.grid, "settings": self.settings}


def parse_vary(text: str, *, grid: bool = False) -> tuple[str, tuple]:
    """``NAME=LOW:HIGH`` (a random range) or ``NAME=V1,V2,...`` (grid values), as the CLI takes it.

    Parameters
    ----------
    text : str
    grid : bool
        Whether a ``LOW:HIGH:STEPS`` grid axis is allowed (``STEPS`` values from LOW to HIGH).

    Returns
    -------
    name : str
    values : tuple of float

    Raises
    ------
    ConfigurationError
        Text that is neither form, or an unknown name.
    """
    name, sep, value = text.partition("=")
    if not sep or name not in PARAMETERS:
        raise ConfigurationError(f"--vary takes NAME=LOW:HIGH or NAME=V1,V2,...; NAME one of {list(PARAMETERS)}, "
                                 f"got {text!r}")
    try:
        if ":" in value:
            parts = [float(v) for v in value.split(":")]
            if len(parts) == 3 and grid:
                steps = int(parts[2])
                if steps != parts[2] or steps < 1:
                    raise ValueError
                return name, tuple(np.linspace(parts[0], parts[1], steps).tolist())
            if len(parts) != 2:
                raise ValueError
            return name, tuple(parts)
        return name, tuple(float(v) for v in value.split(","))
    except ValueError:
        raise ConfigurationError(f"--vary {text!r}: the values must be numbers (LOW:HIGH"
                                 f"{', LOW:HIGH:STEPS' if grid else ''} or V1,V2,...)") from None


#: Per scenario: the metric a sweep's figure shows, its scale to the unit shown, and that unit.
PRIMARY = {"step": ("final_error", 1e3, "mm"), "track": ("rms_error", 1e3, "mm"), "ptp": ("passive_error", 1e3, "mrad"),
           "move": ("final_error", 1e3, "mm or mrad")}

def variant_name(settings: dict) -> str:
    """The sensing variant a sweep's settings name: ``variant``, else realistic or ideal by ``realistic``.

    Parameters
    ----------
    settings : dict

    Returns
    -------
    str
        A key of :data:`~passivearm.experiments.scenarios.VARIANTS`.
    """
    return settings.get("variant") or ("realistic" if settings.get("realistic") else "ideal")


def scenario_settings(scenario: str, *, controlled=None, variant: str = "ideal", duration=None, engine=None,
                      lam=None, payload=None, supervised: bool = False, target=None, amplitude=None, goal=None,
                      move: dict | None = None) -> dict:
    """The settings of a sweep of ``scenario`` from what a user asks, checked against the scenario.

    Parameters
    ----------
    scenario : str
        One of :data:`SCENARIOS`.
    controlled : sequence of str, optional
        The seed's scenarios: one of ``x`` or ``y`` (default ``y``); a move: its coordinates (in ``move``).
    variant : str
        A key of :data:`~passivearm.experiments.scenarios.VARIANTS`.
    duration, engine, lam, payload, target, amplitude : optional
        The scenario's own (None: its default; a PTP sweep's ``lam`` defaults to the PTP planner's).
    supervised : bool
        Supervise the runs (the Python loop).
    goal : sequence of float, optional
        A PTP sweep's joint goal.
    move : dict, optional
        A move sweep's arm and move (``urdf``, ``passive``, ``tip``, ``controlled``, ``to``, ...).

    Returns
    -------
    dict
        Only what was given (and the defaults above).

    Raises
    ------
    ConfigurationError
        An option that does not go with ``scenario``.
    """
    from ..._defaults import PTP_LAMBDA

    if scenario not in SCENARIOS:
        raise ConfigurationError(f"scenario must be one of {list(SCENARIOS)}, got {scenario!r}")
    if scenario != "move" and move:
        raise ConfigurationError(f"--urdf, --to and --start go with the move scenario, not {scenario}")
    if scenario == "move" and not move:
        raise ConfigurationError("a move sweep needs --urdf, --passive, --tip and --controlled")
    if scenario != "move" and controlled is not None and (len(controlled) != 1 or controlled[0] not in ("x", "y")):
        raise ConfigurationError(f"{scenario}: --controlled takes x or y, got {' '.join(controlled)}")
    if scenario != "ptp" and goal is not None:
        raise ConfigurationError("--goal goes with the ptp scenario")
    settings = {"controlled": (controlled or ["y"])[0], "variant": variant, "duration": duration, "engine": engine,
                "lam": PTP_LAMBDA if scenario == "ptp" and lam is None else lam, "payload": payload,
                "supervised": True if supervised else None, "target": target, "amplitude": amplitude,
                "goal": None if goal is None else list(goal)}
    settings.update(move or {})
    return {k: v for k, v in settings.items() if v is not None}


def sweep_spec(scenario: str, vary=(), *, runs: int = 100, seed: int = 0, grid: bool = False, arm_file=None,
               start=None, controlled=None, to=None, hold=None, guard=None, **options) -> SweepSpec:
    """The sweep a user asks for, as the command line states it.

    Parameters
    ----------
    scenario : str
        One of :data:`SCENARIOS`.
    vary : sequence of (str, values) or dict
        The parameters that vary (see :class:`SweepSpec`).
    runs, seed, grid
        As :class:`SweepSpec` takes them.
    arm_file : passivearm.ArmFile, optional
        A move sweep's arm (its settings go to every worker, which reloads it).
    start : (n,) array_like, optional
        A move's start [rad or m] (default the arm's home posture).
    controlled : sequence of str, optional
        The seed's scenarios: ``x`` or ``y``; a move: its r coordinates.
    to, hold, guard : optional
        A move's goals, time held at the goal [s] and singularity guard.
    **options
        :func:`scenario_settings`'s other keywords (``variant``, ``duration``, ``lam``, ...).

    Returns
    -------
    SweepSpec

    Raises
    ------
    ConfigurationError
        A move sweep without its arm or coordinates; an option that does not go with ``scenario``.
    """
    if scenario != "move":  # refused by scenario_settings when given
        move = {"urdf": arm_file, "to": to, "start": start} if arm_file or to or start is not None else None
    elif arm_file is None or not controlled:
        raise ConfigurationError("a move sweep needs --urdf, --passive, --tip and --controlled")
    else:
        start = arm_file.load().limits.home() if start is None else start
        move = {**arm_file.settings(), "controlled": list(controlled), "to": list(to or ()),
                "start": [float(v) for v in start], "hold": hold, "guard": guard}
    settings = scenario_settings(scenario, controlled=None if scenario == "move" else controlled, move=move, **options)
    return SweepSpec(scenario, vary, runs=runs, seed=seed, grid=grid, settings=settings)
