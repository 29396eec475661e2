"""What the simulation loop (and the hardware loop) needs of a controller and of a plant.

The loop knows these protocols and nothing else of the objects behind them; every controller in
:mod:`passivearm.control` and both plants of :mod:`passivearm.sim.plant` implement them (checked
by ``tests/test_contracts.py``).
"""

from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

import numpy as np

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
        """The state at the start of a phase, from the measured ``(q, qd)`` at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].
        q, qd : (n,) array_like
            Measured joint positions [rad or m] and velocities.

        Returns
        -------
        state
            The controller's own (immutable) state.
        """

    def step(self, state: Any, t: float, q, qd) -> tuple:
        """The torques for one sample; pure (no side effects).

        Parameters
        ----------
        state
            The state :meth:`initial_state` or the previous step returned.
        t : float
            Time [s].
        q, qd : (n,) array_like
            Measured joint positions [rad or m] and velocities.

        Returns
        -------
        tau : (r,) sequence of float
            Active torques in the order of ``arm.active`` [N m or N].
        state
            The next state.
        """

    def desired(self, state: Any, t: float) -> list:
        """Desired values of ``reference_names`` at ``t`` (for the record).

        Parameters
        ----------
        state
            The controller's state.
        t : float
            Time [s].

        Returns
        -------
        list of float
            One per name of ``reference_names`` [m or rad]; NaN where none is defined.
        """

    def measure(self, state: Any) -> float:
        """The law's dynamic singularity measure at the step that returned ``state`` (the
        supervisor watches its sign); NaN for a controller without one (the default).

        Parameters
        ----------
        state
            The controller's state.

        Returns
        -------
        float
        """
        return math.nan

    def mode(self, state: Any) -> Any:
        """Which controlled set is in force (a switching controller's index; None by default):
        when it changes, the supervisor watches the new set's measure afresh.

        Parameters
        ----------
        state
            The controller's state.

        Returns
        -------
        hashable
        """
        return None

    def compiled_form(self) -> Any:
        """What the compiled engines need of this controller (:class:`passivearm._forms.ControllerForm`
        on the seed's arm, :class:`~passivearm._forms.TreeControllerForm` on compiled tree dynamics),
        or None where only the Python cycle can run it (the default).

        Returns
        -------
        ControllerForm or TreeControllerForm or None
        """
        return None


@runtime_checkable
class BasicController(Protocol):
    """The least a controller of one's own needs (:class:`Controller` without ``measure`` and
    ``mode``): the loop runs it as one whose measure is NaN and whose mode never changes."""

    arm: Arm | None
    dt: float
    reference_names: tuple

    def initial_state(self, t: float, q, qd) -> Any: ...

    def step(self, state: Any, t: float, q, qd) -> tuple: ...

    def desired(self, state: Any, t: float) -> list: ...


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
        """The state at ``(q, qd)`` with the brakes given.

        Parameters
        ----------
        q, qd : (n,) array_like
            Joint positions [rad or m] and velocities.
        brakes : sequence of bool
            One per passive joint (True: engaged).

        Returns
        -------
        state
            The plant's state (a :class:`~passivearm.sim.plant.PlantState`).
        """

    def switch_brakes(self, state: Any, brakes) -> Any:
        """The state after a brake command at a sample instant (engaging a moving joint is an impact).

        Parameters
        ----------
        state
            The current state.
        brakes : sequence of bool
            One per passive joint.

        Returns
        -------
        state
        """

    def advance(self, state: Any, tau, dt: float, brakes) -> Any:
        """The state ``dt`` later with the active torques ``tau`` held.

        Parameters
        ----------
        state
            The current state.
        tau : (r,) array_like
            Active torques [N m or N] (clamped at ``arm.limits.effort``).
        dt : float
            Sample length [s].
        brakes : sequence of bool
            One per passive joint.

        Returns
        -------
        state
        """

    def set_holding_torques(self, holding: dict) -> None:
        """Brakes that hold at most ``holding[position]`` from now on (a brake-slip fault).

        Parameters
        ----------
        holding : dict of int to float
            Position of the brake among the passive joints -> holding torque [N m].
        """

    def readings(self, state: Any) -> tuple:
        """What the encoders see of ``state`` (a joint with a compliant drive is read on its motor).

        Parameters
        ----------
        state

        Returns
        -------
        q, qd : (n,) ndarray
        """

    def stiffest(self, state: Any, dt: float) -> tuple:
        """The joint whose friction is fastest at ``state`` (what a divergence report names).

        Parameters
        ----------
        state
        dt : float
            The sample period [s].

        Returns
        -------
        joint : int
        time_constant : float
            Its inertia over its friction's slope in its velocity [s] (inf without friction).
        step : float
            The integration step [s].
        """

    def compiled_form(self) -> Any:
        """What the compiled engines need of this plant (:class:`passivearm._forms.PlantForm` for
        the seed arm's, :class:`~passivearm._forms.TreePlantForm` for the tree engine), or None
        where only the Python cycle can integrate it (the default).

        Returns
        -------
        PlantForm or TreePlantForm or None
        """
        return None


@runtime_checkable
class ArmIO(Protocol):
    """The arm as the loop sees it (your drivers, or :class:`~passivearm.sim.SimulatedArm`):
    implement these five methods, and ``emergency_stop()`` where the hardware allows it.

    The loop copies what :meth:`read` returns (a driver may reuse its buffers) and checks its
    shape, type and finiteness every sample; it writes only finite torques.

    Two optional members:

    - ``emergency_stop()``: zero torque on every motor and every brake engaged, callable from any
      thread while another call of the driver is in progress (a drive's safe-torque-off input and
      the brakes' relay, or the bus's own emergency command), latched: a command that arrives after
      it (a hung write that completes) is not obeyed. The loop's watchdog calls it when a
      driver call hangs (:mod:`passivearm.sim.watchdog`); without it, ``run_loop`` warns at start
      that nothing can stop the arm during a hung call.
    - ``simulated = True``: the driver's clock is a simulation's, not the computer's (the
      watchdog, which measures on the computer's clock, is not armed).
    """

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """The encoders now.

        Returns
        -------
        q, qd : (n,) ndarray
            Positions [rad or m] and velocities, order of ``arm.joints``.
        """

    def write_torques(self, tau) -> None:
        """Command the motors.

        Parameters
        ----------
        tau : (r,) list of float
            Torques in the order of ``arm.active`` [N m or N]; always finite (the loop checks).
        """

    def set_brakes(self, engaged) -> None:
        """Command the brakes.

        Parameters
        ----------
        engaged : tuple of bool
            One per passive joint, order of ``arm.passive`` (True: engaged).
        """

    def now(self) -> float:
        """A monotonic clock.

        Returns
        -------
        float
            [s].
        """

    def wait_until(self, t: float) -> None:
        """Return at (or as soon as possible after) clock time ``t``.

        Parameters
        ----------
        t : float
            [s].
        """
