"""The ``passivearm`` command: a thin shell over the library (``commands``: each command declared
beside its handler; ``_common``: what they share)."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import warnings

from .. import _atomic
from .._atomic import MANIFEST as MANIFEST
from .._atomic import output_folder
from .._signals import TERMINATION_SIGNALS, Interrupted, exit_status, signals_raise
from .._version import __version__
from .._words import SweepStopped
from ..errors import PassiveArmError
from ..sim.stops import SAFE_STATE
from . import commands  # noqa: F401  (declares the commands)
from ._common import DECLARED, _fail, _Parser, _UsageError, declare


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="passivearm", description="Control of manipulators with passive joints (Arai & Tachi).",
                     allow_abbrev=False)
    parser.add_argument("--version", action="version", version=f"passivearm {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in DECLARED:  # as commands.py declares them
        declare(subparsers, name)
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit status: 0 done, 2 bad input or a refused plan (one
    line on stderr), 3 a run that stopped early (the reason on stderr), 130 interrupted."""
    if "matplotlib" in sys.modules:  # the command line writes figures to files; the library leaves the backend alone
        sys.modules["matplotlib"].use("Agg")
    else:  # matplotlib is loaded only by a command that draws, and then takes this
        os.environ["MPLBACKEND"] = "Agg"
    with warnings.catch_warnings():  # restores showwarning
        warnings.showwarning = _one_line_warning
        status = _dispatch(argv)
    if argv is None and status > 128:  # the process ends now: a second Ctrl-C while it exits changes nothing
        for number in (signal.SIGINT, *TERMINATION_SIGNALS):
            signal.signal(number, signal.SIG_IGN)
    return status


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library warning on the command line: one line on stderr, no source line."""
    print(f"passivearm: warning: {message}", file=sys.stderr if file is None else file)


def _dispatch(argv) -> int:
    """The command's exit status. Its output folder ``--out`` is created and locked before it runs
    (``args.out`` is then its path) and removed again if it fails before writing to it; files not
    renamed into place were never complete."""
    try:
        args = build_parser().parse_args(argv)
        with contextlib.ExitStack() as folder:
            if "out" in vars(args):
                args.out = folder.enter_context(output_folder(args.out, "--out"))
            with signals_raise(), _atomic.recording() as written:  # SIGTERM and SIGHUP end a command as Ctrl-C does
                status = args.run(args)
            _atomic.tidy(written)
        return status
    except _UsageError as exc:
        return _fail(str(exc), 2)
    except (PassiveArmError, OSError) as exc:
        return _fail(f"passivearm: error: {exc}", 2)
    except SweepStopped as exc:
        return _fail(f"passivearm: stopped: {exc}", 3)
    except (KeyboardInterrupt, Interrupted) as exc:
        # A run over ArmIO (passivearm.safety.run_loop) has engaged its brakes by now; a sweep's note says what it kept.
        said = (getattr(exc, "__notes__", None) or [SAFE_STATE])[-1]
        by = f" by {exc.name}" if isinstance(exc, Interrupted) else ""
        return _fail(f"passivearm: interrupted{by}; {said}", exit_status(exc))
