"""The ``passivearm`` command: a thin shell over the library (one module per group of commands,
each command declared beside its handler)."""

from __future__ import annotations

import argparse
import signal
import sys
import warnings

from .. import _atomic
from .._atomic import MANIFEST as MANIFEST
from .._signals import TERMINATION_SIGNALS, Interrupted, exit_status, signals_raise
from ..errors import PassiveArmError
from . import own_arm, seed_arm, sweep  # noqa: F401  (each declares its commands)
from ._common import FOLDERS, _by, _Parser, _UsageError, declare

#: The commands, in the order ``passivearm --help`` lists them.
COMMANDS = ("coupling", "step", "track", "ptp", "reproduce", "move", "robustness", "sweep", "bench", "switch", "adapt", "singularity-map")


def build_parser() -> argparse.ArgumentParser:
    from importlib.metadata import PackageNotFoundError, version

    try:
        __version__ = version("passivearm")
    except PackageNotFoundError:  # run from a source tree that was not installed
        __version__ = "unknown"
    parser = _Parser(prog="passivearm", description="Control of manipulators with passive joints (Arai & Tachi).",
                     allow_abbrev=False)
    parser.add_argument("--version", action="version", version=f"passivearm {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        declare(commands, name)
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit status: 0 done, 2 bad input or a refused plan (one
    line on stderr), 3 a run that stopped early (the reason on stderr), 130 interrupted."""
    import matplotlib

    matplotlib.use("Agg")  # the command line writes figures to files; the library leaves the backend alone
    show, warnings.showwarning = warnings.showwarning, _one_line_warning
    try:
        status = _dispatch(argv)
    finally:
        warnings.showwarning = show
    if argv is None and status > 128:  # the process ends now: a second Ctrl-C while it exits changes nothing
        for number in (signal.SIGINT, *TERMINATION_SIGNALS):
            signal.signal(number, signal.SIG_IGN)
    return status


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library warning on the command line: one line on stderr, no source line."""
    print(f"passivearm: warning: {message}", file=sys.stderr if file is None else file)


def _dispatch(argv) -> int:
    """The command's exit status; its output folders (locked while it runs) are removed again if it
    fails before writing to them, and files not renamed into place were never complete."""
    try:
        args = build_parser().parse_args(argv)
        with FOLDERS:
            with signals_raise(), _atomic.recording() as written:  # SIGTERM and SIGHUP end a command as Ctrl-C does
                status = args.run(args)
            _atomic.tidy(written)
        return status
    except _UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except (PassiveArmError, OSError) as exc:
        print(f"passivearm: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Interrupted) as exc:
        # Simulated runs hold no real brakes; a run over ArmIO (passivearm.safety.run_loop) has engaged them by now.
        print(f"passivearm: interrupted{_by(exc)}; brakes engaged, motors off", file=sys.stderr)
        return exit_status(exc)
