"""What the simulation loop (and the hardware loop) needs of a controller and of a plant.

The loop knows these protocols and nothing else of the objects behind them; every controller in
:mod:`passivearm.control` and both plants of :mod:`passivearm.sim.plant` implement them (checked
by ``tests/test_contracts.py``).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from ..models.base import Arm


@runtime_checkable
class Controller(Protocol):
    """A pure sampled controller.

    ``step(state, t, q, qd) -> (tau, state)`` has no side effects: the torque (one per active
    joint, order of ``arm.active`` [N m or N]) and the controller's next state depend only on its
    arguments; the integral, the mode and anything else it remembers live in ``state``.

    Attributes
    ----------
    arm : Arm or None
        The controller's model of the arm (None for a controller without one, such as a replay);
        the supervisor predicts with it.
    dt : float
        The period it samples at [s].
    reference_names : tuple of str
        The coordinates whose desired values :meth:`desired` gives (may be empty).
    """

    arm: Arm | None
    dt: float
    reference_names: tuple

    def initial_state(self, t: float, q, qd) -> Any:
        """The state at the start of a phase, from the measured ``(q, qd)`` at time ``t``."""

    def step(self, state: Any, t: float, q, qd) -> tuple:
        """``(tau, next state)`` for the measured ``(q, qd)`` at time ``t``."""

    def desired(self, state: Any, t: float) -> list:
        """Desired values of ``reference_names`` at ``t`` (for the record)."""


@runtime_checkable
class Plant(Protocol):
    """The simulated arm: brakes switched at sample instants, torques held over a sample.

    The native plant is pure (its state is the :class:`~passivearm.sim.plant.PlantState` it is
    given and returns); the MuJoCo plant carries its state in its own ``MjData`` and its own
    copy of the model (one plant per run; ``advance`` continues from where it left off).

    Attributes
    ----------
    arm : Arm
        The true arm.
    engine : str
        ``"native"`` or ``"mujoco"``.
    """

    arm: Arm
    engine: str

    def reset(self, q, qd, brakes) -> Any:
        """The state at rest or moving at ``(q, qd)`` with the brakes given (one bool per passive joint)."""

    def switch_brakes(self, state: Any, brakes) -> Any:
        """The state after a brake command at a sample instant (engaging a moving joint is an impact)."""

    def advance(self, state: Any, tau, dt: float, brakes) -> Any:
        """The state ``dt`` later with the active torques ``tau`` held."""

    def set_holding_torques(self, holding: dict) -> None:
        """Brakes that hold at most ``holding[position]`` [N m] from now on."""
