"""What every command shares: how a command is declared, the option types and the options several
commands take, the arm a command loads, its output folder, its progress bar and its exit status."""

from __future__ import annotations

import argparse
import importlib
import math
import sys

from .._words import ELBOWS, FAULT_KINDS
from .._words import START_XY as START_XY
from ..errors import ConfigurationError, PassiveArmError


def later(module: str, name: str):
    """``module.name``, imported when it is first called: a command loads what it uses, ``--help`` nothing."""
    return lambda *args, **kwargs: getattr(importlib.import_module(module), name)(*args, **kwargs)


parse_named = later("passivearm.models.load", "parse_named")


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line and exits with status 2."""

    def error(self, message):
        raise _UsageError(f"{self.prog}: {message}")


class _UsageError(Exception):
    """A bad command line (argparse's message)."""


class Arg:
    """One argument as ``add_argument`` takes it; called, the same with other keywords (or flags)."""

    def __init__(self, *flags, **keywords):
        self.flags, self.keywords = flags, keywords

    def __call__(self, *flags, **keywords) -> Arg:
        return Arg(*(flags or self.flags), **{**self.keywords, **keywords})


class OneOf(tuple):
    """Arguments of which a command takes one at most (a mutually exclusive group): ``OneOf((a, b))``."""


#: Each command: its help line, its arguments, whether it takes ``--urdf`` (None, "optional" or
#: "required") and its handler; filled by :func:`command` where each handler is written.
DECLARED: dict = {}


def command(name: str, help: str, *arguments, arm: str | None = None):
    """Declare the command ``name`` with its ``arguments`` (Arg, OneOf, or tuples of them) on the
    handler it decorates; the handler takes the parsed arguments and returns the exit status."""
    return lambda handler: DECLARED.setdefault(name, (help, arguments, arm, handler))[-1]


def declare(commands, name: str) -> None:
    """Add the declared command ``name`` to ``commands`` (no abbreviations: ``--dur`` is not ``--duration``)."""
    help, arguments, arm, handler = DECLARED[name]
    parser = commands.add_parser(name, help=help, allow_abbrev=False)
    if arm is not None:
        _add(parser.add_argument_group("your own arm (URDF as its maker ships it)"),
             (URDF[0](required=arm == "required"), URDF[1:]))
    _add(parser, arguments)
    parser.set_defaults(run=_needs_urdf(handler) if arm == "optional" else handler)


def _add(parser, arguments) -> None:
    for argument in arguments:
        if isinstance(argument, Arg):
            parser.add_argument(*argument.flags, **argument.keywords)
        else:
            _add(parser.add_mutually_exclusive_group() if isinstance(argument, OneOf) else parser, argument)


# -- option types --------------------------------------------------------------------------------

def _number(convert, accept, words: str):
    """An argparse type: ``convert(text)`` (int or float) that ``accept`` takes, else "must be ``words``"."""
    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            kind = "whole number" if convert is int else "number"
            raise argparse.ArgumentTypeError(f"must be a {kind}, got {text!r}") from None
        if not accept(value):
            raise argparse.ArgumentTypeError(f"must be {words}, got {value}")
        return value

    return parse


def _whole(lowest: int, highest: int, shown: str | None = None):
    """A whole number from ``lowest`` to ``highest`` (written ``shown`` in the message)."""
    return _number(int, lambda v: lowest <= v <= highest, f"from {lowest} to {shown or highest}")


_finite = _number(float, math.isfinite, "a finite number")
_positive = _number(float, lambda v: math.isfinite(v) and v > 0, "a positive number")
_nonnegative = _number(float, lambda v: math.isfinite(v) and v >= 0, "a non-negative number")


def _parsed(parse, form: str | None = None):
    """An argparse type from a parser: its library error's message, or "expected ``form``" on a ValueError."""
    def convert(text: str):
        try:
            return parse(text)
        except PassiveArmError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        except (ValueError, argparse.ArgumentTypeError):
            raise argparse.ArgumentTypeError(f"expected {form}, got {text!r}") from None

    return convert


def _named(value, form: str, separator: str = "="):
    """An argparse type: ``NAME<separator>VALUE`` (:func:`~passivearm.models.load.parse_named`), VALUE by ``value``."""
    def parse(text: str):
        name, rest = parse_named(text, separator)
        return name, value(rest)

    return _parsed(parse, form)


_pair = _named(_finite, "JOINT=VALUE with a finite number")
_limit_value = _parsed(lambda text: _named(_positive, "")(text) if "=" in text else _positive(text),
                       "a positive number or JOINT=VALUE with one")


# -- arguments several commands take ------------------------------------------------------------

PAYLOAD = Arg("--payload", type=_nonnegative, default=0.0, help="unmodelled tip payload of the plant [kg]")
SEED = Arg("--seed", type=_whole(0, 2**32 - 1, "2**32 - 1"), default=0, help="noise seed (0 to 2**32 - 1)")
ENGINE = Arg("--engine", choices=("native", "mujoco"), default="native", help="physics engine (default native)")
ELBOW = Arg("--elbow", choices=ELBOWS, default="down", help="start posture (default down: psi > 0, elbow below x)")
GIF = Arg("--gif", action="store_true", help="also write an animation, motion.gif")
START = Arg("--start", nargs="+", type=_finite, metavar="Q",
            help="start joint positions, at rest [rad] (default zero where the limits allow, else mid-range)")
CONTROLLED = Arg("--controlled", choices=("x", "y"), default="y", help="the controlled coordinate (default y)")
DURATION = Arg("--duration", type=_positive, default=3.0, help="run length [s] (default %(default)s)")
LAM = Arg("--lam", type=_positive, default=10.0, help="triple pole magnitude lambda [1/s] (default %(default)s)")
TARGET = Arg("--target", type=_finite, default=None, help="target [m] (default 0.05 for y, 0.45 for x)")
GUARD = Arg("--guard", type=_positive, default=1e-3, help="stop below this |singularity measure| (default 1e-3)")
FAULT = Arg("--fault", action="append", type=_parsed(later("passivearm.sim.faults", "parse_fault")), default=[], metavar="KIND[=V][:JOINT]@T",
            help=f"inject a fault at T seconds (repeatable); kinds: {', '.join(FAULT_KINDS)}")


def SENSING(realistic: str = "encoders, velocity by differences, torque noise and limit") -> tuple:
    """The sensing variant: ``--realistic`` (its help ``realistic``), ``--observer``, ``--hardware``."""
    return (Arg("--realistic", action="store_true", help=realistic),
            Arg("--observer", action="store_true", help="realistic, velocities by the model-based Kalman observer"),
            Arg("--hardware", action="store_true", help="the hardware scenario: stick-slip, coarse encoders, DAC, delay"))


def OUT(default: str) -> Arg:
    return Arg("--out", default=default, help=f"output folder (default {default})")


def _variant(args):
    """The sensing variant the flags ask for (:data:`passivearm.experiments.VARIANTS`)."""
    if args.hardware and args.observer:
        raise ConfigurationError("--hardware and --observer are different sensing chains; give one")
    from ..experiments.scenarios import VARIANTS
    return VARIANTS[next((name for name in ("hardware", "observer", "realistic") if getattr(args, name)), "ideal")]


#: A value for each of some joints, ``J=V``, and xacro-style ``NAME:=VALUE`` (called with a flag and help).
JOINT_VALUES = Arg(nargs="+", type=_pair, default=[], metavar="J=V")
ASSIGNMENTS = Arg(nargs="+", type=_named(str, "NAME:=VALUE", ":="), default=[], metavar="NAME:=VALUE")
#: The options that describe one's own arm, shared by every command that takes ``--urdf``.
URDF = (
    Arg("--urdf", help="the arm's URDF, xacro (*.xacro) or MJCF file (MJCF: root <mujoco>)"),
    Arg("--passive", nargs="+", metavar="JOINT", help="its passive joints"),
    Arg("--tip", metavar="FRAME", help="its tip frame (a link, a fixed joint or a joint)"),
    Arg("--gravity", nargs=3, type=_finite, default=None, metavar=("GX", "GY", "GZ"),
        help="gravity in the base frame [m/s^2] (default 0 0 -9.81; an MJCF file's own)"),
    JOINT_VALUES("--lock", help="lock joints at positions [rad or m] (off the chain: URDF at 0, MJCF at ref)"),
    JOINT_VALUES("--friction", help="viscous friction [N m s/rad] (default the URDF's <dynamics damping>)"),
    JOINT_VALUES("--coulomb", help="Coulomb friction of the plant [N m] (default the URDF's <dynamics friction>)"),
    JOINT_VALUES("--armature", help="reflected rotor inertia [kg m^2]"),
    Arg("--torque-limit", nargs="+", type=_limit_value, default=None, metavar="N_or_J=V",
        help="motor torque limits [N m]: one value for all, or J=V (default the URDF's effort)"),
    ASSIGNMENTS("--xacro-arg", dest="xacro_args", help="a xacro file's arguments, as on xacro's command line"),
    ASSIGNMENTS("--package", metavar="NAME:=FOLDER", dest="packages",
                help="folders of the ROS packages a xacro file's $(find NAME) names"),
    Arg("--balance-inertia", action="store_true", default=False, help="apply MuJoCo's balanceinertia to links whose "
        "inertias break A + B >= C (MuJoCo refuses them), on both engines; each link changed is said"),
    Arg("--dynamics", choices=("compiled", "pinocchio"), default="compiled", help="the arm's dynamics: compiled "
        "recursions (default) or a Pinocchio call per quantity (the reference: slower, equal to round-off)"))


def _needs_urdf(handler):
    """``handler``, refusing options of one's own arm given without ``--urdf`` (they would be ignored)."""
    def run(args) -> int:
        given = [arg.flags[0] for arg in URDF[1:] if getattr(args, arg.keywords.get("dest") or arg.flags[0][2:]
                                                              .replace("-", "_")) != arg.keywords.get("default")]
        if given and not args.urdf:
            raise ConfigurationError(f"{', '.join(given)} {'goes' if len(given) == 1 else 'go'} with --urdf")
        return handler(args)

    return run


def _arm_file(args):
    """The arm file the URDF options describe (an :class:`~passivearm.models.load.ArmFile`)."""
    from ..models.load import ArmFile
    if not args.passive or not args.tip:
        raise ConfigurationError("--urdf needs --passive JOINT [JOINT ...] and --tip FRAME")
    return ArmFile.from_pairs(args.urdf, args.passive, args.tip, **{key: getattr(args, key) for key in (
        "torque_limit", "gravity", "dynamics", "balance_inertia", "lock", "friction", "coulomb", "armature",
        "xacro_args", "packages")})


def _start(args, arm):
    """``--start`` or the arm's home posture (zero where the limits allow, else mid-range), said aloud."""
    if args.start is None:
        q0 = arm.limits.home()
        print(f"start (default: zero where the limits allow, else mid-range): "
              f"{', '.join(f'{j} = {v:+.4f}' for j, v in zip(arm.joints, q0))} rad")
        return q0
    if len(args.start) != arm.n:
        raise ConfigurationError(f"--start needs {arm.n} joint values for {list(arm.joints)}, got {len(args.start)}")
    import numpy as np
    return np.array(args.start)


# -- output ----------------------------------------------------------------------------------------

def _lines(lines) -> None:
    print("\n".join(lines))


def _wrote(paths) -> None:
    print(f"wrote {', '.join(str(path) for path in paths)}")


def _show(run, out, *args, **kwargs) -> None:
    """Print ``run``'s summary, then write its files into ``out`` (``run.write``) and name them."""
    _lines(run.summary())
    _wrote(run.write(out, *args, **kwargs))


def _stopped(result) -> int:
    """Exit status of a finished run: 0, or 3 with the reason on stderr when it stopped early."""
    if not result.stopped:
        return 0
    if result.faults:
        print(f"  detected: {result.faults[0]} (value {result.faults[0].value:.4g})")
    return _fail(f"passivearm: stopped: {result.stopped}", 3)


def _fail(line: str, status: int) -> int:
    """Say ``line`` on stderr; the exit status ``status``."""
    print(line, file=sys.stderr)
    return status
