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
#: The options :meth:`ArmFile.from_pairs` takes as ``(name, value)`` pairs.
_PAIRED = {"lock", "friction", "coulomb", "armature", "xacro_args", "packages"}


def parse_named(text: str, separator: str = "=") -> tuple[str, str]:
    """``"NAME<separator>VALUE"`` as ``(name, value text)``: a joint's value as the command line
    writes it (``wrist_3_joint=0.2``), or a xacro argument (``name:=value``, ``separator=":="``).

    Raises
    ------
    ConfigurationError
        Text without the separator or without a name.

    Examples
    --------
    >>> parse_named("wrist_3_joint=0.2"), parse_named("arm_id:=fr3", ":=")
    (('wrist_3_joint', '0.2'), ('arm_id', 'fr3'))
    """
    name, sep, value = str(text).partition(separator)
    if not (sep and name):
        raise ConfigurationError(f"expected NAME{separator}VALUE, got {text!r}")
    return name, value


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
    def from_pairs(cls, path, passive, tip: str, *, torque_limit=(), **options) -> ArmFile:
        """The arm file as a command line states it: the per-joint options (``lock``, ``friction``,
        ``coulomb``, ``armature``, ``xacro_args``, ``packages``) as ``(name, value)`` pairs, each name
        once; ``torque_limit`` one number for every motor or ``(joint, effort)`` pairs, or both.

        Raises
        ------
        ConfigurationError
            A name given twice, or more than one torque limit for every motor.

        Examples
        --------
        >>> ArmFile.from_pairs("ur5.urdf", ["elbow_joint"], "tool0", torque_limit=[50.0, ("shoulder_pan_joint", 80.0)],
        ...                    lock=[("wrist_3_joint", 0.2)]).options["limits"]
        {'shoulder_pan_joint': {'effort': 80.0}}
        """
        for key in _PAIRED & set(options):
            pairs = list(options[key] or ())
            options[key] = dict(pairs)
            if len(options[key]) != len(pairs):
                raise ConfigurationError(f"--{key.removesuffix('s').replace('_', '-')} names a joint or value twice")
        given = list(torque_limit or ())
        efforts = [item for item in given if not isinstance(item, tuple)]
        if len(efforts) > 1:
            raise ConfigurationError(f"--torque-limit takes one value for all motors or J=V pairs, got {efforts}")
        limits = {joint: {"effort": effort} for joint, effort in (item for item in given if isinstance(item, tuple))}
        return cls(path, passive, tip, {**options, "limits": limits or None, "effort": efforts[0] if efforts else None})

    @classmethod
    def from_settings(cls, settings: dict) -> ArmFile:
        """The arm file :meth:`settings` describes (other keys of ``settings`` are ignored)."""
        if not settings.get("urdf") or not settings.get("passive") or not settings.get("tip"):
            raise ConfigurationError("an arm needs its file, passive joints and tip (urdf, passive and tip)")
        return cls(settings["urdf"], settings["passive"], settings["tip"],
                   {key: settings.get(key) for key in ARM_OPTIONS})
