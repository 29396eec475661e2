"""Plants: the simulated arm with holding brakes, integrated between control samples.

Brakes are hybrid dynamics on the passive joints:

* a held joint has zero velocity and acceleration; the free joints move by the reduced dynamics
  ``M_FF qdd_F = u_F - b_F`` (:meth:`Arm.forward_dynamics` with ``held``);
* releasing a brake frees its joint;
* engaging the brake of a moving joint is a perfectly plastic impact: the brake's impulse acts
  only on the newly held joints, so the generalized momentum of the joints that stay free is
  conserved, ``(M qd+)_F = (M qd-)_F`` with ``qd+_H = 0``, i.e. ``qd+_F = M_FF^-1 (M qd-)_F``;
* a finite ``holding_torque`` [N m]: while the torque needed to hold a joint,
  ``(M qdd + b - u)_H``, stays within it the joint is held; beyond it the joint slips, with the
  brake's kinetic torque ``holding_torque`` opposing the slip, until its velocity returns to
  zero, when the brake grips again.

Brake commands change only at sample instants; the torque is held between samples (zero-order
hold) and the plant is integrated by ``substeps`` RK4 steps per sample.

Friction stiffer than those steps (a light link behind a file's ``damping`` or ``friction``) is
integrated stably rather than explicitly:

* viscous damping whose fastest mode ``M^-1 Gamma`` decays within ``models.mujoco_model.DAMPING_STEPS`` of an RK4
  step is integrated implicitly, as MuJoCo's ``implicitfast`` does:
  ``(M_FF + h Gamma_F) (qd' - qd)_F = h (u - b)_F``, ``q' = q + h qd'`` (first order, stable for
  any inertia); where the damping is not stiff the plant stays the plain RK4 it was;
* the arm's own Coulomb friction (its file's), where smoothed its time constant is under an
  integration step, becomes the exact stick-slip of :mod:`passivearm.sim.friction` (friction
  added by the plant, ``passive_coulomb``, stays smoothed as it is asked for).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import lazy_loader
import numpy as np

from .. import _checks
from .._defaults import DEFAULT_DT
from .._forms import PlantForm, TreePlantForm
from ..errors import ConfigurationError
from ..models.base import Arm, implicit_damping_step
from ..models.mujoco_model import STIFF_SOLIMP, file_model, mujoco_model, stiff_damping, stiff_solref
from .drives import DrivenArm, advance_drives, drives_of
from .friction import StickSlip, advance_stick_slip, stick_slip_of
from .integrate import rk4_step
from .protocols import Plant

mujoco = lazy_loader.load("mujoco")  # loaded when a MuJoCo plant is made

_COULOMB_SMOOTHING = 1e-3  # rad/s: Coulomb friction is -Fc tanh(qd / this)


class PlantState(NamedTuple):
    """True state of the simulated arm.

    Attributes
    ----------
    q, qd : (n,) ndarray
        Joint positions and velocities.
    locked : tuple of bool
        Per passive joint: held still by its brake now (engaged and not slipping).
    stuck : frozenset of int
        Joints held still by their stick-slip friction now.
    motor : tuple of (k,) ndarray
        With compliant drives: the motors' angles [rad] and velocities [rad/s] in joint units, in
        the order of the drives; empty otherwise.
    """

    q: np.ndarray
    qd: np.ndarray
    locked: tuple
    stuck: frozenset = frozenset()  # joints held by stick-slip friction now (see passivearm.sim.friction)
    motor: tuple = ()  # (angles, velocities) of the drives' motors in joint units (see passivearm.sim.drives)


#: How many integration steps the smoothed Coulomb law's time constant must span to be integrated
#: as smoothed; below that, the arm's own dry friction (its file's) is exact stick-slip.
_COULOMB_STEPS = 1


def _stiff_coulomb(arm: Arm, coulomb: np.ndarray, step: float) -> bool:
    """Whether the smoothed Coulomb law's time constant ``M_jj * smoothing / coulomb_j`` of some
    joint is under ``_COULOMB_STEPS`` integration steps of length ``step`` at the arm's home posture."""
    inertia = np.diag(arm.mass_matrix(arm.limits.home()))
    with np.errstate(divide="ignore"):
        tau = np.where(coulomb > 0, inertia * _COULOMB_SMOOTHING / coulomb, np.inf)
    return bool(np.min(tau) < _COULOMB_STEPS * step)


def time_constants(arm: Arm, q, qd, coulomb=None, implicit=None) -> np.ndarray:
    """Per joint, the time constant of its friction at ``(q, qd)`` [s]: its inertia ``M_jj`` over
    the slope of its friction torque in its velocity (the viscous damping the arm's ``bias``
    carries, plus the smoothed Coulomb law's ``coulomb_j / 1e-3 rad/s`` near rest); ``inf`` for a
    joint without friction. An explicit integrator needs steps well below the smallest of them.

    Parameters
    ----------
    arm : Arm
    q, qd : (n,) array_like
        [rad or m, rad/s or m/s].
    coulomb : (n,) array_like, optional
        Dry friction levels [N m or N] the plant adds (smoothed as ``tanh(qd / 1e-3)``).
    implicit : (n,) array_like, optional
        Viscous damping the plant integrates implicitly [N m s/rad] (left out: no step limit).

    Returns
    -------
    (n,) ndarray
    """
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    M = arm.mass_matrix(q)
    step = 1e-6
    slopes = np.empty(arm.n)
    for j in range(arm.n):  # the slope of b_j in qd_j at qd (viscous, plus Coriolis terms), central difference
        up, down = qd.copy(), qd.copy()
        up[j] += step
        down[j] -= step
        slopes[j] = (arm.bias(q, up)[j] - arm.bias(q, down)[j]) / (2 * step)
    if coulomb is not None:
        slopes = slopes + np.asarray(coulomb, dtype=float) / _COULOMB_SMOOTHING
    if implicit is not None:
        slopes = slopes - np.asarray(implicit, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(slopes > 1e-12, np.diag(M) / slopes, np.inf)


def _joint_indices(value, n: int, name: str) -> list:
    """Joint indices: whole numbers in [0, n), or ConfigurationError naming ``name``."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ConfigurationError(f"{name} must be a sequence of joint indices, got {value!r}")
    indices = list(value)
    if not all(type(i) in _checks.REAL_SCALARS and float(i).is_integer() and 0 <= i < n for i in indices):
        raise ConfigurationError(f"{name} must hold joint indices in [0, {n}), got {value!r}")
    return [int(i) for i in indices]


def impact_velocities(arm: Arm, q, qd, held) -> np.ndarray:
    """Velocities just after the joints ``held`` are stopped by their brakes (plastic impact).

    Conserves the generalized momentum ``(M qd)_F`` of the joints that stay free.

    Parameters
    ----------
    arm : Arm
    q : (n,) array_like
        Joint positions [rad or m], in the order of ``joints``.
    qd : (n,) array_like
        Joint velocities [rad/s or m/s].
    held : sequence of int
        Indices of the joints stopped (and of those already held).

    Returns
    -------
    (n,) ndarray
        [rad/s or m/s]; zero at ``held``.
    """
    _checks.arm(arm)
    q, qd = _checks.vector(q, arm.n, "q"), _checks.vector(qd, arm.n, "qd")
    held = _joint_indices(held, arm.n, "held")
    if not held or not np.any(qd[held]):
        return qd
    free = [i for i in range(arm.n) if i not in held]
    M = arm.mass_matrix(q)
    after = np.zeros_like(qd)
    if free:
        after[free] = np.linalg.solve(M[np.ix_(free, free)], (M @ qd)[free])
    return after


class NativePlant(Plant):
    """The arm integrated by RK4 with hybrid brakes (see the module docstring).

    Parameters
    ----------
    arm : Arm
        The true arm (may differ from the controller's model: payload, scaled parameters).
    substeps : int
        RK4 steps per control sample.
    passive_coulomb : float
        Unmodelled Coulomb friction on every passive joint [N m], added to the arm's own
        ``arm.coulomb`` (both smoothed as ``tanh(qd / 1e-3 rad/s)``).
    holding_torque : float
        Brake holding torque [N m]; ``inf`` for a brake that never slips.
    stick_slip : dict of str or int to StickSlip, optional
        Dry friction that sticks (:mod:`passivearm.sim.friction`), per joint: static and kinetic
        levels, exact sticking, event-driven integration. With it, every dry friction of the plant
        is stick-slip: a joint's Coulomb level (``arm.coulomb``, plus ``passive_coulomb`` on
        passive joints) adds to both of its levels (a joint not named has it as both).
    drives : dict of str or int to Drive, optional
        Compliant harmonic drives on active joints (:mod:`passivearm.sim.drives`): motor inertia
        and friction, gear stiffness, damping and lost motion, the encoder on the motor. With
        stick-slip friction too, links and motors are integrated as one system
        (:class:`~passivearm.sim.drives.DrivenArm`) and a driven joint's stick-slip acts on its
        motor (where a harmonic drive's dry friction is).
    """

    engine = "native"

    def __init__(self, arm: Arm, *, substeps: int = 2, passive_coulomb: float = 0.0, holding_torque: float = math.inf,
                 stick_slip=None, drives=None):
        _checks.arm(arm)
        substeps = _checks.integer(substeps, "substeps", low=1)
        passive_coulomb = _checks.finite_scalar(passive_coulomb, "passive_coulomb", nonnegative=True)
        holding_torque = _checks.finite_scalar(holding_torque, "holding_torque", positive=True, infinite=True)
        if not holding_torque > 0:
            raise ConfigurationError(f"holding_torque must be positive [N m], got {holding_torque}")
        self.arm = arm
        self.substeps = int(substeps)
        self.passive_coulomb = float(passive_coulomb)
        self.holding_torque = float(holding_torque)
        self.holding = [self.holding_torque] * len(arm.passive)  # per brake [N m]
        self._passive = list(arm.passive)
        self._active = list(arm.active)
        self._coulomb = arm.coulomb
        self._coulomb[self._passive] += self.passive_coulomb
        self._has_coulomb = bool(np.any(self._coulomb))
        self.effort = arm.limits.effort[self._active]
        self._clamped = bool(np.isfinite(self.effort).any())
        # An arm's closed-form kernels integrate it on floats while its brakes never slip.
        self._kernels = arm.kernels if not np.any(self._coulomb[self._active]) else None
        self._stick = stick_slip_of(arm, stick_slip)
        if not self._stick and np.any(arm.coulomb) and _stiff_coulomb(arm, arm.coulomb, DEFAULT_DT / self.substeps):
            # Smoothed, the file's dry friction on a light link is stiffer than any explicit step
            # (frictionloss 0.01 N m on a UR5e wrist of 1.3e-4 kg m^2: 13 us): it sticks exactly instead.
            self._stick = {j: StickSlip(0.0, 0.0) for j in range(arm.n) if self._coulomb[j] > 0}
        if self._stick:
            for j in range(arm.n):  # every dry friction sticks: a Coulomb level adds to both of its levels
                if self._coulomb[j] > 0:
                    named = self._stick.get(j, StickSlip(0.0, 0.0))
                    self._stick[j] = dataclasses.replace(named, static=named.static + float(self._coulomb[j]),
                                                         kinetic=named.kinetic + float(self._coulomb[j]))
            self._coulomb = np.zeros(arm.n)
            self._has_coulomb = False
            self._kernels = None
            if holding_torque != math.inf:
                raise ConfigurationError("brakes that slip (a finite holding_torque) are not modelled with stick-slip "
                                         "friction; give one or the other")
        self._drives = drives_of(arm, drives)
        self._driven = None
        if self._drives:
            if holding_torque != math.inf:
                raise ConfigurationError("compliant drives are not combined with slipping brakes")
            self._kernels = None
            if self._stick:  # one system of links and motors; a driven joint's dry friction is its motor's
                self._driven = DrivenArm(arm, self._drives)
                motors = {j: arm.n + i for i, j in enumerate(self._drives)}
                self._stick = {motors.get(j, j): friction for j, friction in self._stick.items()}
        # Damping too stiff for the step is integrated implicitly (module docstring), with
        # stick-slip friction too; compliant drives integrate their own system and keep it explicit.
        self._damping = None if self._drives else stiff_damping(arm, DEFAULT_DT / self.substeps)
        if self._damping is not None:
            self._kernels = None
        self._scalar_arm = self._kernels is not None
        self._fast = self._scalar_arm and self.holding_torque == math.inf
        # An arm with compiled tree dynamics (URDF arms) takes a sample with every brake holding in
        # one compiled call (models.tree.advance: rk4_step's stages); free-joint masks per brake command.
        self._tree, self._free = arm.tree, {}
        self._tree_fast = (self._tree is not None and not self._stick and not self._drives and self._damping is None
                           and holding_torque == math.inf)
        if self._tree is not None:
            from ..models import tree

            self._advance_tree = tree.advance
            self._active_index = np.array(self._active, dtype=np.int64)

    def compiled_form(self):
        """What the compiled engine needs of this plant, or None where it cannot serve it.

        Returns
        -------
        PlantForm or TreePlantForm or None
            A :class:`PlantForm` on the seed's closed-form fast path (brakes that never slip), a
            :class:`TreePlantForm` on compiled tree dynamics with every brake holding (no
            stick-slip, drives or stiff damping), else None.
        """
        if self._tree_fast:
            return TreePlantForm(self._tree.arrays[:2], self.substeps, self._coulomb.copy(), _COULOMB_SMOOTHING,
                                 np.array(self.effort, dtype=float), self._active_index.copy(),
                                 np.array(self._passive, dtype=np.int64))
        if not self._fast:
            return None
        kernels = self._kernels
        return PlantForm((kernels.A, kernels.B, kernels.k, kernels.L, kernels.D1, kernels.D2), self.substeps,
                         float(self._coulomb[1]), _COULOMB_SMOOTHING, float(self.effort[0]))

    def set_holding_torques(self, holding: dict) -> None:
        """Brakes that hold at most ``holding[position]`` [N m] from now on (a brake-slip fault).

        Parameters
        ----------
        holding : dict of int to float
            Position of the brake among the passive joints -> holding torque [N m].
        """
        if not holding:
            return
        if self._stick and any(math.isfinite(v) for v in holding.values()):
            raise ConfigurationError("a slipping brake is not modelled with stick-slip friction on the native engine")
        for index, value in holding.items():
            self.holding[index] = float(value)
        self._fast = self._scalar_arm and all(h == math.inf for h in self.holding)
        self._tree_fast = self._tree_fast and all(h == math.inf for h in self.holding)

    def reset(self, q, qd, brakes) -> PlantState:
        q, qd = np.array(q, dtype=float), np.array(qd, dtype=float)
        motor = ()
        if self._drives:  # the motors start where their joints are (the gears untwisted), at their speed
            joints = list(self._drives)
            motor = (q[joints].copy(), qd[joints].copy())
        return self.switch_brakes(PlantState(q, qd, (False,) * len(self._passive), frozenset(), motor), brakes)

    def stiffest(self, state: PlantState, dt: float) -> tuple[int, float, float]:  # Plant.stiffest
        taus = time_constants(self.arm, state.q, state.qd, self._coulomb if self._has_coulomb else None,
                              self._damping)
        j = int(np.argmin(taus))
        return j, float(taus[j]), dt / self.substeps

    def readings(self, state: PlantState) -> tuple[np.ndarray, np.ndarray]:
        """What the encoders see: the joint angles and velocities, except that a joint with a
        drive is read on its motor (in joint units), as on the seed's arm.

        Parameters
        ----------
        state : PlantState

        Returns
        -------
        q, qd : (n,) ndarray
        """
        if not self._drives:
            return state.q, state.qd
        q, qd = state.q.copy(), state.qd.copy()
        joints = list(self._drives)
        q[joints], qd[joints] = state.motor
        return q, qd

    def switch_brakes(self, state: PlantState, brakes) -> PlantState:
        """Apply a brake command at a sample instant (engaging a moving joint is a plastic impact).

        Parameters
        ----------
        state : PlantState
        brakes : sequence of bool
            One per passive joint (True: engaged).

        Returns
        -------
        PlantState
        """
        brakes = tuple(bool(b) for b in brakes)
        newly = [j for j, on, was in zip(self._passive, brakes, state.locked) if on and not was]
        # The impulse acts on every engaged joint (the ones already held stay at zero velocity);
        # the joints left free keep their generalized momentum.
        engaged = [j for j, on in zip(self._passive, brakes) if on]
        qd = impact_velocities(self.arm, state.q, state.qd, engaged) if newly else state.qd
        return PlantState(state.q, qd, brakes, state.stuck, state.motor)

    def _torques(self, u: np.ndarray, qd: np.ndarray) -> np.ndarray:
        if not self._has_coulomb:
            return u
        return u - self._coulomb * np.tanh(qd / _COULOMB_SMOOTHING)

    def _rk4(self, q, qd, h: float, held: tuple, torques):
        """One RK4 step, or where the damping is stiff one step implicit in it (MuJoCo's implicitfast)."""
        if self._damping is None:
            return rk4_step(self.arm, q, qd, h, held, torques)
        return implicit_damping_step(self.arm, q, qd, h, held, torques, self._damping)

    def advance(self, state: PlantState, tau, dt: float, brakes) -> PlantState:
        """Integrate one sample of length ``dt`` with the active torques ``tau`` held constant.

        The torques are clamped at the active joints' ``arm.limits.effort`` first (the motors
        cannot give more).

        Parameters
        ----------
        state : PlantState
            The state at the sample instant.
        tau : (r,) array_like
            Active torques [N m or N].
        dt : float
            Sample length [s].
        brakes : sequence of bool
            One per passive joint (True: engaged).

        Returns
        -------
        PlantState
        """
        if self._tree_fast:  # every brake holds, on compiled tree dynamics: clamp, scatter and RK4 in one call
            try:
                free, locked = self._free[brakes]
            except (KeyError, TypeError):
                locked = tuple(bool(b) for b in brakes)
                free = np.ones(self.arm.n, dtype=np.int64)
                free[[j for j, on in zip(self._passive, locked) if on]] = 0
                self._free[locked] = (free, locked)
            q, qd = self._advance_tree(*self._tree.arrays, state.q, state.qd, np.asarray(tau, dtype=float),
                                       self._active_index, self.effort, self._coulomb, _COULOMB_SMOOTHING,
                                       dt / self.substeps, self.substeps, free)
            return PlantState(q, qd, locked, state.stuck, state.motor)
        if self._clamped:
            tau = np.clip(np.asarray(tau, dtype=float), -self.effort, self.effort)
        if self._fast:
            return self._advance_two_link(state, tau, dt)
        u = np.zeros(self.arm.n)
        u[self._active] = tau
        if self._driven is not None:  # drives and stick-slip friction: the stacked system, event by event
            n, joints = self.arm.n, list(self._drives)
            x, xd = np.concatenate((state.q, state.motor[0])), np.concatenate((state.qd, state.motor[1]))
            u_x = np.concatenate((u, u[joints]))
            u_x[joints] = 0.0  # a driven joint's torque is its gear's; the motor gets the command
            braked = [j for j, lock in zip(self._passive, state.locked) if lock]
            x, xd, stuck = advance_stick_slip(self._driven, x, xd, u_x, dt, self.substeps, braked, self._stick,
                                              state.stuck)
            return PlantState(x[:n], xd[:n], state.locked, stuck, (x[n:], xd[n:]))
        if self._drives:
            held = tuple(j for j, lock in zip(self._passive, state.locked) if lock)
            q, qd, phi, phid = advance_drives(self.arm, state.q, state.qd, state.motor[0], state.motor[1], u, dt,
                                              self.substeps, held, self._drives, self._torques)
            return PlantState(q, qd, state.locked, state.stuck, (phi, phid))
        if self._stick:
            braked = [j for j, lock in zip(self._passive, state.locked) if lock]
            q, qd, stuck = advance_stick_slip(self.arm, state.q, state.qd, u, dt, self.substeps, braked, self._stick,
                                              state.stuck, damping=self._damping)
            return PlantState(q, qd, state.locked, stuck)
        h = dt / self.substeps
        q, qd, locked = state.q, state.qd, list(state.locked)
        if all(value == math.inf for value in self.holding):
            # Every brake holds (the common case): the held set is the brakes' command, no slip to track.
            brakes = tuple(bool(b) for b in brakes)
            held = tuple(j for j, on in zip(self._passive, brakes) if on)
            for _ in range(self.substeps):
                q, qd = self._rk4(q, qd, h, held, lambda qd_: self._torques(u, qd_))
            return PlantState(q, qd, brakes, state.stuck, state.motor)
        for _ in range(self.substeps):
            locked = self._update_grip(q, qd, u, brakes, locked)
            held = tuple(j for j, lock in zip(self._passive, locked) if lock)
            slipping = [(j, on) for j, on, lock in zip(self._passive, brakes, locked) if on and not lock]
            before = qd.copy()

            def torques(qd_):
                u_ = self._torques(u, qd_)
                for j, _ in slipping:
                    u_ = u_.copy() if u_ is u else u_
                    # Kinetic brake torque against the slip: its direction is the velocity's (at the
                    # step's start, or within it for a joint that starts slipping from rest).
                    direction = np.sign(before[j]) or np.sign(qd_[j])
                    u_[j] -= self.holding[self._passive.index(j)] * direction
                return u_

            q, qd = self._rk4(q, qd, h, held, torques)
            for j, _ in slipping:
                if before[j] != 0.0 and np.sign(qd[j]) != np.sign(before[j]):  # the slip stopped within the step
                    qd = qd.copy()
                    qd[j] = 0.0
        return PlantState(q, qd, tuple(locked))

    def _update_grip(self, q, qd, u, brakes, locked):
        """Which engaged brakes hold at this instant (finite holding torque)."""
        if all(h == math.inf for h in self.holding):
            return [bool(b) for b in brakes]
        result = []
        for index, (j, on) in enumerate(zip(self._passive, brakes)):
            if not on:
                result.append(False)
                continue
            if not locked[index] and qd[j] != 0.0:
                result.append(False)  # still slipping
                continue
            held = tuple(jj for jj, b in zip(self._passive, brakes) if b)
            qdd = self.arm.forward_dynamics(q, qd, self._torques(u, qd), held)
            reaction = (self.arm.mass_matrix(q) @ qdd + self.arm.bias(q, qd) - self._torques(u, qd))[j]
            result.append(abs(reaction) <= self.holding[index])
        return result

    def _advance_two_link(self, state: PlantState, tau, dt: float) -> PlantState:
        """RK4 on floats by the arm's closed-form kernels (the fast path of the native engine)."""
        (phi, psi), (dphi, dpsi) = state.q.tolist(), state.qd.tolist()
        phi, psi, dphi, dpsi = self._kernels.advance(phi, psi, dphi, dpsi, float(tau[0]), dt / self.substeps,
                                                     self.substeps, state.locked[0], float(self._coulomb[1]),
                                                     _COULOMB_SMOOTHING)
        return PlantState(np.array([phi, psi]), np.array([dphi, dpsi]), state.locked)


class MujocoPlant(Plant):
    """The same arm simulated by MuJoCo (RK4), brakes as joint equality constraints switched at run time.

    An arm loaded from an MJCF file runs on that file as MuJoCo compiles it, meshes and all
    (:func:`~passivearm.models.mujoco_model.file_model`; ``model_source`` is ``"file"``) where it
    compiles here and is this arm; any other arm, or a file whose meshes are missing (a warning
    says so), on the mesh-free model built from the arm (``"arm"``).

    The model carries the arm's limits (joint ranges, the motors' force ranges at
    ``arm.limits.effort``) and friction (``damping``, and ``frictionloss`` for ``arm.coulomb``
    plus ``passive_coulomb``: MuJoCo's soft dry friction, which lets a joint creep where the
    native engine's smoothed Coulomb law would too, but with another profile).

    An engaged brake activates the equality ``q_j = q_j(engage)`` (stiff solref), so the held
    joint is still up to MuJoCo's constraint softness; the impact of engaging a moving joint is
    resolved by MuJoCo's constraint solver rather than by the momentum formula.

    Parameters
    ----------
    arm : Arm
        The true arm (its MuJoCo model is built from it, one copy per plant).
    substeps : int
        MuJoCo steps per sample.
    dt : float
        Sample period [s].
    passive_coulomb : float
        Extra dry friction on every passive joint [N m].
    stick_slip : dict of str or int to StickSlip, optional
        Per joint, its kinetic level becomes the joint's ``frictionloss`` (MuJoCo's dry friction
        has one level and is a soft constraint: no breakaway torque above it, no Stribeck curve,
        and a joint held below it creeps; the native engine's stick-slip model sticks exactly).
    """

    engine = "mujoco"

    def __init__(self, arm: Arm, *, substeps: int = 4, dt: float = DEFAULT_DT, passive_coulomb: float = 0.0,
                 stick_slip=None):
        _checks.arm(arm)
        passive_coulomb = _checks.finite_scalar(passive_coulomb, "passive_coulomb", nonnegative=True)
        substeps = _checks.integer(substeps, "substeps", low=1)
        dt = _checks.finite_scalar(dt, "dt", positive=True)
        self.arm = arm
        self.substeps = int(substeps)
        self.dt = float(dt)
        # An arm loaded from an MJCF file runs on that file as MuJoCo compiles it (meshes and all)
        # where it compiles here and is this arm; any other arm on the mesh-free model built from it.
        self.model = file_model(arm, timestep=self.dt / self.substeps, brakes=True)
        self.model_source = "arm" if self.model is None else "file"
        if self.model is None:
            self.model = mujoco_model(arm, timestep=self.dt / self.substeps, brakes=True)
        self.data = mujoco.MjData(self.model)
        self._passive = list(arm.passive)
        self._active = list(arm.active)
        self._dof = [self.model.joint(name).dofadr[0] for name in arm.joints]
        self._qpos = [self.model.joint(name).qposadr[0] for name in arm.joints]
        self._act = [self.model.actuator(arm.joints[j]).id for j in self._active]
        self._brakes = [self.model.equality(f"brake_{arm.joints[j]}").id for j in self._passive]
        # Joints of the file held off the arm (fingers, a lock=): where the arm holds them.
        self._held = {int(self.model.joint(name).qposadr[0]): value for name, value in getattr(arm, "locked", {}).items()
                      if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name) >= 0}
        self.effort = arm.limits.effort[self._active]  # the motors' forcerange in the model
        if passive_coulomb:
            for j in self._passive:
                self.model.dof_frictionloss[self._dof[j]] += float(passive_coulomb)
        for j, friction in stick_slip_of(arm, stick_slip).items():
            # MuJoCo's dry friction has one level: the kinetic one (no breakaway above it, no
            # Stribeck curve), and it is a soft constraint: a joint held below that level creeps.
            # A Coulomb level already there adds to it, as on the native engine.
            self.model.dof_frictionloss[self._dof[j]] += friction.kinetic
        # Dry friction as stiff as the brakes: MuJoCo's default friction constraint (solref 0.02 s)
        # lets a joint creep below its level; at twice the step it sticks almost as the native
        # engine's exact model does (on the seed's y step with 0.2 N m on psi: 0.49 mrad apart in
        # psi instead of 7.1, tests/test_hardware_realism.py). Passive joints too: a slipping brake
        # is dry friction at its holding torque.
        dofs = set(np.flatnonzero(self.model.dof_frictionloss > 0).tolist()) | {self._dof[j] for j in self._passive}
        for dof in sorted(dofs):
            self.model.dof_solref[dof] = stiff_solref(self.model.opt.timestep)
            self.model.dof_solimp[dof] = STIFF_SOLIMP
        self._friction = [float(self.model.dof_frictionloss[self._dof[j]]) for j in self._passive]
        self.holding = [math.inf] * len(self._passive)

    def set_holding_torques(self, holding: dict) -> None:
        """Brakes that hold at most ``holding[position]`` [N m] from now on (a brake-slip fault).

        A slipping brake is MuJoCo's dry friction (``frictionloss``) at its holding torque in
        place of the joint equality.

        Parameters
        ----------
        holding : dict of int to float
            Position of the brake among the passive joints -> holding torque [N m].
        """
        for index, value in (holding or {}).items():
            self.holding[index] = float(value)

    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.qpos[self._qpos].copy(), self.data.qvel[self._dof].copy()

    def readings(self, state: PlantState) -> tuple[np.ndarray, np.ndarray]:  # Plant.readings: no drives here
        return state.q, state.qd

    def stiffest(self, state: PlantState, dt: float) -> tuple[int, float, float]:  # Plant.stiffest
        taus = time_constants(self.arm, state.q, state.qd)  # frictionloss is a constraint here, not a slope
        j = int(np.argmin(taus))
        return j, float(taus[j]), dt / self.substeps

    def reset(self, q, qd, brakes) -> PlantState:
        mujoco.mj_resetData(self.model, self.data)
        for address, value in self._held.items():
            self.data.qpos[address] = value
        self.data.qpos[self._qpos] = q
        self.data.qvel[self._dof] = qd
        self.data.eq_active[self._brakes] = False  # the file's own equalities and the held fingers stay
        mujoco.mj_forward(self.model, self.data)
        return self.switch_brakes(PlantState(*self._read(), (False,) * len(self._passive)), brakes)

    def switch_brakes(self, state: PlantState, brakes) -> PlantState:
        brakes = tuple(bool(b) for b in brakes)
        for index, (j, on) in enumerate(zip(self._passive, brakes)):
            slips = self.holding[index] != math.inf
            brake = self._brakes[index]
            if on and not state.locked[index]:  # MuJoCo's joint equality holds q - qpos0 at eq_data[0]
                self.model.eq_data[brake][:] = 0.0
                self.model.eq_data[brake][0] = self.data.qpos[self._qpos[j]] - self.model.qpos0[self._qpos[j]]
            self.data.eq_active[brake] = on and not slips
            self.model.dof_frictionloss[self._dof[j]] = self._friction[index] + (self.holding[index] if on and slips else 0.0)
        return PlantState(state.q, state.qd, brakes)

    def advance(self, state: PlantState, tau, dt: float, brakes) -> PlantState:
        if abs(dt - self.dt) > 1e-12:
            raise ConfigurationError(f"this MuJoCo plant was built for dt = {self.dt} s, got {dt}")
        self.data.ctrl[:] = 0.0
        self.data.ctrl[self._act] = tau
        warned = int(self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
        q, qd = self._read()
        if int(self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number) != warned:
            # MuJoCo resets a state whose accelerations blew up; report it as the divergence it is.
            q, qd = np.full_like(q, np.nan), np.full_like(qd, np.nan)
        return PlantState(q, qd, state.locked)


def model_step(arm: Arm, dt: float = DEFAULT_DT):
    """One sample of ``arm`` as the native plant takes it, from a reading: what the supervisor's
    model predicts with (:class:`passivearm.supervisor.Supervisor`'s ``step``), so that dry friction
    sticks and breaks away in the prediction exactly as in the simulation (a joint with a file's
    ``frictionloss`` on a light link sticks within a sample; the forward dynamics at the reading
    would carry its friction through the whole sample). A joint with dry friction that reads
    exactly still is taken as stuck.

    Parameters
    ----------
    arm : Arm
        The controller's model.
    dt : float
        Sample period [s].

    Returns
    -------
    callable
        ``step(q, qd, tau, brakes) -> (q, qd)``.
    """
    plant = NativePlant(arm)
    dt = _checks.period(dt)
    friction = sorted(plant._stick)

    def step(q, qd, tau, brakes):
        stuck = frozenset(j for j in friction if qd[j] == 0.0)
        after = plant.advance(PlantState(np.asarray(q, dtype=float), np.asarray(qd, dtype=float), tuple(brakes), stuck),
                              tau, dt, brakes)
        return after.q, after.qd

    return step


def make_plant(arm: Arm, *, engine: str = "native", dt: float = DEFAULT_DT, substeps: int | None = None,
               integration_step: float | None = None, passive_coulomb: float = 0.0, holding_torque: float = math.inf,
               stick_slip=None, drives=None):
    """A plant by engine name, ``"native"`` or ``"mujoco"``.

    The integration step is ``dt / substeps``; ``integration_step`` [s] may be given instead and
    must divide the sample period ``dt`` into a whole number of steps (to 1e-9 relative).

    Parameters
    ----------
    arm : Arm
        The true arm.
    engine : {"native", "mujoco"}
    dt : float
        Sample period [s].
    substeps : int, optional
        Integration steps per sample (default 2 native, 4 MuJoCo).
    integration_step : float, optional
        The step [s] instead of ``substeps``.
    passive_coulomb : float
        Extra Coulomb friction on every passive joint [N m].
    holding_torque : float
        Brake holding torque [N m] (native engine; ``inf``: never slips).
    stick_slip : dict of str or int to StickSlip, optional
        Friction that sticks, per joint (:mod:`passivearm.sim.friction`); on MuJoCo only its
        kinetic level, as ``frictionloss``.
    drives : dict of str or int to Drive, optional
        Compliant drives on active joints (native engine only).

    Returns
    -------
    NativePlant or MujocoPlant
    """
    _checks.arm(arm)
    dt = _checks.finite_scalar(dt, "dt", positive=True)
    if integration_step is not None:
        integration_step = _checks.finite_scalar(integration_step, "integration_step", positive=True)
        if substeps is not None:
            raise ConfigurationError("give substeps or integration_step, not both")
        if not (math.isfinite(integration_step) and integration_step > 0):
            raise ConfigurationError(f"integration_step must be positive [s], got {integration_step}")
        ratio = dt / integration_step
        substeps = round(ratio)
        if substeps < 1 or abs(substeps - ratio) > 1e-9 * ratio:
            raise ConfigurationError(
                f"integration_step {integration_step} s does not divide the sample period {dt} s into whole steps"
            )
    if engine == "native":
        return NativePlant(arm, substeps=substeps or 2, passive_coulomb=passive_coulomb, holding_torque=holding_torque,
                           stick_slip=stick_slip, drives=drives)
    if engine == "mujoco":
        if holding_torque != math.inf:
            raise ConfigurationError("a finite holding_torque is modelled by the native engine only")
        if drives:
            raise ConfigurationError("compliant drives (drives=) need the native engine")
        return MujocoPlant(arm, substeps=substeps or 4, dt=dt, passive_coulomb=passive_coulomb, stick_slip=stick_slip)
    raise ConfigurationError(f"unknown engine {engine!r}; valid engines are ['native', 'mujoco']")
