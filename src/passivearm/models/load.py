"""One entry for every arm file: URDF, xacro (expanded to URDF) or MJCF, told apart by the file's
name and root element."""

from __future__ import annotations

import dataclasses
import os
import pathlib
import warnings

from .. import _checks
from ..errors import ConfigurationError, ModelError
from .mjcf import is_mjcf, load_mjcf
from .urdf import PinocchioArm, load_urdf, urdf_arm
from .xacro_files import expand_xacro, is_xacro

#: Gravity of a URDF arm when none is given (URDF does not state it) [m/s^2].
URDF_GRAVITY = (0.0, 0.0, -9.81)


def load_arm(path, passive, tip: str, *, friction=None, coulomb=None, armature=None, gravity=None, lock=None,
             limits=None, allow_underactuated: bool = False, dynamics: str = "compiled",
             balance_inertia: bool = False, xacro_args=None, packages=None) -> PinocchioArm:
    """Load an arm from a URDF, a xacro file (``*.xacro``: :mod:`passivearm.models.xacro_files`)
    or an MJCF file (root ``<mujoco>``: :func:`passivearm.models.mjcf.load_mjcf`).

    Parameters
    ----------
    path : str or path-like
    passive : sequence of str
        The joints without an actuator.
    tip : str
        The tip frame: a URDF link or joint, an MJCF body or site.
    friction, coulomb, armature, limits : dict, optional
        Overrides of the file's values, ``{joint: value}`` (see :func:`passivearm.load_urdf`).
    gravity : (3,) array_like, optional
        [m/s^2]; default 0 0 -9.81 for URDF, the file's ``<option gravity>`` for MJCF.
    lock : dict, optional
        ``{joint: position}`` of joints to hold fixed (other joints off the chain are held at
        zero in a URDF, at their reference positions in an MJCF).
    allow_underactuated : bool
    dynamics : {"compiled", "pinocchio"}
    balance_inertia : bool
        Apply MuJoCo's ``balanceinertia`` to links whose principal moments break the triangle
        inequality ``A + B >= C`` (MuJoCo refuses them; the native engine runs them as they are),
        so that both engines run the same arm; a warning lists each link changed
        (:func:`passivearm.models.mujoco_model.balance_inertia`).
    xacro_args : dict of str to str, optional
        A xacro file's ``<xacro:arg>`` values (``name:=value`` on xacro's command line).
    packages : dict of str to path, optional
        Folders of the ROS packages a xacro file's ``$(find ...)`` names (those with a
        ``package.xml`` in a folder above the file are found).

    Returns
    -------
    PinocchioArm

    Raises
    ------
    ModelError
        A file that is neither, or that gives no arm (see the loaders).
    """
    balance_inertia = _checks.flag(balance_inertia, "balance_inertia")
    allow_underactuated = _checks.flag(allow_underactuated, "allow_underactuated")
    options = dict(friction=friction, coulomb=coulomb, armature=armature, limits=limits,
                   allow_underactuated=allow_underactuated, dynamics=dynamics)
    if is_mjcf(path):
        arm = load_mjcf(path, passive, tip, gravity=gravity, lock=lock, **options)
    else:
        urdf = dict(gravity=URDF_GRAVITY if gravity is None else gravity, lock=lock, **options)
        if is_xacro(path):
            arm = urdf_arm(expand_xacro(path, xacro_args, packages), str(path), passive, tip, **urdf)
        elif (xacro_args or packages) and os.path.isfile(path):
            raise ModelError(f"{path}: xacro_args and packages are for xacro files (*.xacro)")
        else:
            arm = load_urdf(path, passive, tip, **urdf)
    if not balance_inertia:
        return arm
    from .mujoco_model import balance_inertia as balance

    arm, changes = balance(arm)
    for link, (before, after) in changes.items():
        warnings.warn(f"{path}: balance_inertia set link {link}'s principal moments of inertia "
                      f"({', '.join(f'{v:.3g}' for v in before)}) to ({', '.join(f'{v:.3g}' for v in after)}) kg m^2 "
                      f"(MuJoCo's balanceinertia)", stacklevel=2)
    return arm


#: What an :class:`ArmFile` may say besides its path, passive joints and tip: :func:`load_arm`'s
#: keywords, and ``effort``, one torque limit [N m] for every motor that ``limits`` does not name.
ARM_OPTIONS = ("gravity", "lock", "friction", "coulomb", "armature", "limits", "effort", "dynamics", "balance_inertia",
               "xacro_args", "packages")


@dataclasses.dataclass(frozen=True)
class ArmFile:
    """An arm file and how to load it, as data: the command line builds one from its options, a
    sweep's workers reload the arm from its :meth:`settings`.

    Attributes
    ----------
    path : str
        The URDF, xacro or MJCF file.
    passive : tuple of str
        The joints without an actuator.
    tip : str
        The tip frame.
    options : dict
        Keys of :data:`ARM_OPTIONS` (None values are dropped).

    Examples
    --------
    >>> arm_file = ArmFile("ur5.urdf", ["elbow_joint"], "tool0", {"effort": 50.0, "lock": None})
    >>> sorted(arm_file.settings())  # what a worker reloads, arm_file.load() the arm
    ['effort', 'passive', 'tip', 'urdf']
    """

    path: str
    passive: tuple
    tip: str
    options: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.path, (str, os.PathLike)) or not str(self.path):
            raise ConfigurationError(f"path must name the arm's file, got {self.path!r}")
        if not isinstance(self.tip, str) or not self.tip:
            raise ConfigurationError(f"tip must name a frame, got {self.tip!r}")
        if not isinstance(self.options, dict):
            raise ConfigurationError(f"options must be a dict of {list(ARM_OPTIONS)}, got {self.options!r}")
        if isinstance(self.passive, str) or not all(isinstance(j, str) for j in self.passive):
            raise ConfigurationError(f"passive must be a sequence of joint names, got {self.passive!r}")
        unknown = sorted(set(self.options) - set(ARM_OPTIONS))
        if unknown:
            raise ConfigurationError(f"unknown arm options {unknown}; they are {list(ARM_OPTIONS)}")
        object.__setattr__(self, "path", os.fspath(self.path))
        object.__setattr__(self, "passive", tuple(self.passive))
        object.__setattr__(self, "options", {k: v for k, v in self.options.items() if v is not None})

    def load(self, *, allow_underactuated: bool = False) -> PinocchioArm:
        """The arm (:func:`load_arm`), with ``effort`` on every motor ``limits`` does not name.

        Parameters
        ----------
        allow_underactuated : bool
            Take an arm with more passive joints than motors (point-to-point by sequential release).

        Returns
        -------
        PinocchioArm
        """
        options = dict(self.options)
        effort = options.pop("effort", None)
        arm = load_arm(self.path, self.passive, self.tip, allow_underactuated=allow_underactuated, **options)
        if effort is None:
            return arm
        effort = _checks.finite_scalar(effort, "effort", positive=True)
        named = set(options.get("limits") or ())
        return arm.with_limits({arm.joints[j]: {"effort": effort} for j in arm.active if arm.joints[j] not in named})

    def settings(self) -> dict:
        """The arm as plain data with absolute paths (the file's, the packages' folders), for
        workers that reload it; :meth:`from_settings` reads it back.

        Returns
        -------
        dict
        """
        options = dict(self.options)
        if "packages" in options:
            options["packages"] = {name: str(pathlib.Path(folder).resolve()) for name, folder in options["packages"].items()}
        if "gravity" in options:
            options["gravity"] = [float(g) for g in options["gravity"]]
        return {"urdf": str(pathlib.Path(self.path).resolve()), "passive": list(self.passive), "tip": self.tip, **options}

    @classmethod
    def from_settings(cls, settings: dict) -> ArmFile:
        """The arm file :meth:`settings` describes (other keys of ``settings`` are ignored)."""
        if not settings.get("urdf") or not settings.get("passive") or not settings.get("tip"):
            raise ConfigurationError("an arm needs its file, passive joints and tip (urdf, passive and tip)")
        return cls(settings["urdf"], settings["passive"], settings["tip"],
                   {key: settings.get(key) for key in ARM_OPTIONS})
