"""What every command shares: how a command is declared, the option types and the options several
commands take, the arm a command loads, its output folder, its progress bar and its exit status."""

from __future__ import annotations

import argparse
import contextlib
import math
import pathlib
import sys

import numpy as np

from .._atomic import output_folder
from .._signals import Interrupted
from ..errors import ConfigurationError, PassiveArmError
from ..experiments import VARIANTS
from ..models.load import ArmFile
from ..plan.ik import ELBOWS
from ..sim.faults import FAULT_KINDS, parse_fault


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line and exits with status 2."""

    def error(self, message):
        raise _UsageError(f"{self.prog}: {message}")


class _UsageError(Exception):
    pass


class Arg:
    """One argument as ``add_argument`` takes it; called, the same argument with other keywords."""

    def __init__(self, *flags, **keywords):
        self.flags, self.keywords = flags, keywords

    def __call__(self, **keywords) -> Arg:
        return Arg(*self.flags, **{**self.keywords, **keywords})

    def add(self, parser) -> None:
        parser.add_argument(*self.flags, **self.keywords)


class OneOf(tuple):
    """Arguments of which a command takes one at most (a mutually exclusive group)."""

    def __new__(cls, *args: Arg):
        return super().__new__(cls, args)


#: Each command: its help line, its arguments, whether it takes ``--urdf`` (None, "optional" or
#: "required") and its handler; filled by :func:`command` where each handler is written.
DECLARED: dict = {}


def command(name: str, help: str, *arguments, arm: str | None = None):
    """Declare the command ``name`` with its ``arguments`` (Arg, OneOf, or tuples of them) on the
    handler it decorates; the handler takes the parsed arguments and returns the exit status."""
    def declare(handler):
        DECLARED[name] = (help, arguments, arm, handler)
        return handler

    return declare


def declare(commands, name: str) -> None:
    """Add the declared command ``name`` to the sub-parsers ``commands`` (no abbreviated options:
    ``--dur`` is not ``--duration``)."""
    help, arguments, arm, handler = DECLARED[name]
    parser = commands.add_parser(name, help=help, allow_abbrev=False)
    if arm is not None:
        _urdf_group(parser, required=arm == "required")
    _add(parser, arguments)
    parser.set_defaults(run=_needs_urdf(handler) if arm == "optional" else handler)


def _add(parser, arguments) -> None:
    for argument in arguments:
        if isinstance(argument, OneOf):
            _add(parser.add_mutually_exclusive_group(), argument)
        else:
            _add(parser, argument) if isinstance(argument, tuple) else argument.add(parser)


# -- option types --------------------------------------------------------------------------------

def _number(convert, accept, words: str):
    """An argparse type: ``convert(text)`` (int or float) that ``accept`` takes, else "must be ``words``"."""
    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a {'whole ' if convert is int else ''}number, got {text!r}") from None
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


def _named(separator: str, value, form: str):
    """An argparse type: ``NAME<separator>VALUE``, the value converted by ``value``."""
    def parse(text: str):
        name, sep, rest = text.partition(separator)
        try:
            if sep and name:
                return name, value(rest)
        except (ValueError, argparse.ArgumentTypeError):
            pass
        raise argparse.ArgumentTypeError(f"expected {form}, got {text!r}")

    return parse


_pair = _named("=", _finite, "JOINT=VALUE with a finite number")
_assignment = _named(":=", str, "NAME:=VALUE (as on xacro's command line)")
_effort = _named("=", _positive, "a positive number or JOINT=VALUE with one")


def _limit_value(text: str):
    """A torque limit: one positive number for every motor, or ``JOINT=VALUE``."""
    return _effort(text) if "=" in text else _positive(text)


def _parsed(parse):
    """An argparse type from a library parser (its error, one line, as argparse's)."""
    def convert(text: str):
        try:
            return parse(text)
        except PassiveArmError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return convert


_fault = _parsed(parse_fault)


# -- arguments several commands take ------------------------------------------------------------

#: The most repetitions one ``ptp --runs`` takes (100 realistic runs take seconds; this, hours).
MAX_RUNS = 100_000
#: The seed's start posture for all Cartesian experiments (section 5.2) [m].
START_XY = (0.4, 0.0)

PAYLOAD = Arg("--payload", type=_nonnegative, default=0.0, help="unmodelled tip payload of the plant [kg]")
SEED = Arg("--seed", type=_whole(0, 2**32 - 1, "2**32 - 1"), default=0, help="noise seed (0 to 2**32 - 1)")
ENGINE = Arg("--engine", choices=("native", "mujoco"), default="native", help="physics engine (default native)")
ELBOW = Arg("--elbow", choices=ELBOWS, default="down", help="start posture (default down: psi > 0, elbow below the x axis)")
GIF = Arg("--gif", action="store_true", help="also write an animation, motion.gif")
START = Arg("--start", nargs="+", type=_finite, metavar="Q",
            help="start joint positions, at rest [rad] (default zero where the limits allow, else mid-range)")
CONTROLLED = Arg("--controlled", choices=("x", "y"), default="y", help="the controlled coordinate (default y)")
DURATION = Arg("--duration", type=_positive, default=3.0, help="run length [s] (default %(default)s)")
LAM = Arg("--lam", type=_positive, default=10.0, help="triple pole magnitude lambda [1/s] (default %(default)s)")
TARGET = Arg("--target", type=_finite, default=None, help="target [m] (default 0.05 for y, 0.45 for x)")
GUARD = Arg("--guard", type=_positive, default=1e-3, help="stop below this |singularity measure| (default 1e-3)")
FAULT = Arg("--fault", action="append", type=_fault, default=[], metavar="KIND[=V][:JOINT]@T",
            help=f"inject a fault at T seconds (repeatable); kinds: {', '.join(FAULT_KINDS)}")


def SENSING(realistic: str = "encoders, velocity by differences, torque noise and limit") -> tuple:
    """The sensing variant: ``--realistic`` (its help ``realistic``), ``--observer``, ``--hardware``."""
    return (Arg("--realistic", action="store_true", help=realistic),
            Arg("--observer", action="store_true", help="realistic, with velocities from the model-based Kalman "
                "observer instead of differences"),
            Arg("--hardware", action="store_true", help="the calibrated hardware scenario: stick-slip friction, "
                "coarser encoders, ripple, DAC, delay"))


def OUT(default: str) -> Arg:
    return Arg("--out", default=default, help=f"output folder (default {default})")


def _variant(args):
    """The sensing variant the flags ask for (:data:`passivearm.experiments.VARIANTS`)."""
    if args.hardware and args.observer:
        raise ConfigurationError("--hardware and --observer are different sensing chains; give one")
    return VARIANTS["hardware" if args.hardware else "observer" if args.observer else
                    "realistic" if args.realistic else "ideal"]


#: The options that describe one's own arm, shared by every command that takes ``--urdf``.
URDF = (
    Arg("--urdf", help="the arm's URDF, xacro (*.xacro) or MJCF file (MJCF: root <mujoco>)"),
    Arg("--passive", nargs="+", metavar="JOINT", help="its passive joints"),
    Arg("--tip", metavar="FRAME", help="its tip frame (a link, a fixed joint or a joint)"),
    Arg("--gravity", nargs=3, type=_finite, default=None, metavar=("GX", "GY", "GZ"),
        help="gravity in the base frame [m/s^2] (default 0 0 -9.81; an MJCF file's own)"),
    Arg("--lock", nargs="+", type=_pair, default=[], metavar="J=V", help="lock joints at positions [rad or m] "
        "(joints off the chain: URDF at 0, MJCF at their ref, by default)"),
    Arg("--friction", nargs="+", type=_pair, default=[], metavar="J=V",
        help="viscous friction [N m s/rad] (default the URDF's <dynamics damping>)"),
    Arg("--coulomb", nargs="+", type=_pair, default=[], metavar="J=V",
        help="Coulomb friction of the plant [N m] (default the URDF's <dynamics friction>)"),
    Arg("--armature", nargs="+", type=_pair, default=[], metavar="J=V", help="reflected rotor inertia [kg m^2]"),
    Arg("--torque-limit", nargs="+", type=_limit_value, default=None, metavar="N_or_J=V",
        help="motor torque limits [N m]: one value for all, or J=V (default the URDF's effort)"),
    Arg("--xacro-arg", nargs="+", type=_assignment, default=[], metavar="NAME:=VALUE", dest="xacro_args",
        help="a xacro file's arguments, as on xacro's command line"),
    Arg("--package", nargs="+", type=_assignment, default=[], metavar="NAME:=FOLDER", dest="packages",
        help="folders of the ROS packages a xacro file's $(find NAME) names"),
    Arg("--balance-inertia", action="store_true", default=False, help="apply MuJoCo's balanceinertia to links whose "
        "inertias break A + B >= C (MuJoCo refuses them), on both engines; each link changed is said"),
    Arg("--dynamics", choices=("compiled", "pinocchio"), default="compiled",
        help="the arm's dynamics: compiled recursions (default) or a Pinocchio call for each quantity "
             "(the reference; slower, the same results to round-off)"))


def _urdf_group(parser, *, required: bool) -> None:
    _add(parser.add_argument_group("your own arm (URDF as its maker ships it)"), (URDF[0](required=required), URDF[1:]))


def _needs_urdf(handler):
    """``handler``, refusing options of one's own arm given without ``--urdf`` (they would be ignored)."""
    def run(args) -> int:
        given = [arg.flags[0] for arg in URDF[1:] if getattr(args, arg.keywords.get("dest") or arg.flags[0][2:]
                                                              .replace("-", "_")) != arg.keywords.get("default")]
        if given and not args.urdf:
            raise ConfigurationError(f"{', '.join(given)} {'goes' if len(given) == 1 else 'go'} with --urdf")
        return handler(args)

    return run


def _arm_file(args) -> ArmFile:
    """The arm file the URDF options describe (``--torque-limit``: one value for every motor, or J=V)."""
    if not args.passive or not args.tip:
        raise ConfigurationError("--urdf needs --passive JOINT [JOINT ...] and --tip FRAME")
    given = args.torque_limit or ()
    efforts = [item for item in given if not isinstance(item, tuple)]
    if len(efforts) > 1:
        raise ConfigurationError(f"--torque-limit takes one value for all motors or J=V pairs, got {efforts}")
    options = {"gravity": args.gravity, "dynamics": args.dynamics, "balance_inertia": args.balance_inertia,
               "limits": {item[0]: {"effort": item[1]} for item in given if isinstance(item, tuple)},
               "effort": efforts[0] if efforts else None}
    for key in ("lock", "friction", "coulomb", "armature", "xacro_args", "packages"):
        options[key] = dict(getattr(args, key))
        if len(options[key]) != len(getattr(args, key)):
            raise ConfigurationError(f"--{key.removesuffix('s').replace('_', '-')} names a joint or value twice")
    return ArmFile(args.urdf, args.passive, args.tip, options)


def _load_arm(args, *, allow_underactuated: bool = False):
    return _arm_file(args).load(allow_underactuated=allow_underactuated)


def _start(args, arm) -> np.ndarray:
    """``--start`` or the arm's home posture (zero where the limits allow, else mid-range), said aloud."""
    if args.start is None:
        q0 = arm.limits.home()
        print(f"start (default: zero where the limits allow, else mid-range): "
              f"{', '.join(f'{j} = {v:+.4f}' for j, v in zip(arm.joints, q0))} rad")
        return q0
    if len(args.start) != arm.n:
        raise ConfigurationError(f"--start needs {arm.n} joint values for {list(arm.joints)}, got {len(args.start)}")
    return np.array(args.start)


# -- output ----------------------------------------------------------------------------------------

#: The output folders of the running command, each locked until the command ends (``main`` closes it).
FOLDERS = contextlib.ExitStack()


def _out_dir(path: str) -> pathlib.Path:
    """The command's output folder, created and locked up front (:func:`passivearm._atomic.output_folder`)."""
    return FOLDERS.enter_context(output_folder(path, "--out"))


@contextlib.contextmanager
def _bar(label: str, unit: str = "run"):
    """``with _bar(label) as progress``: ``progress(done, total)`` draws a bar on a terminal (tqdm), nothing elsewhere."""
    from tqdm import tqdm

    with tqdm(desc=label, unit=unit, file=sys.stderr, leave=False, disable=None) as bar:  # None: off when not a tty
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        yield progress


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
        print(f"  detected: {result.faults[0].kind} of {result.faults[0].joint or 'the arm'} at "
              f"t = {result.faults[0].t:.3f} s (value {result.faults[0].value:.4g})")
    print(f"passivearm: stopped: {result.stopped}", file=sys.stderr)
    return 3


def _by(exc: BaseException) -> str:
    return f" by {exc.name}" if isinstance(exc, Interrupted) else ""
