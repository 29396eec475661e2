"""A progress bar for the library's long calls (sweeps, repeatability and robustness studies,
``reproduce``), which report through a ``progress(done, total)`` callback."""

from __future__ import annotations

import contextlib
import sys

from .errors import ConfigurationError


def progress_bar(label: str, unit: str = "run"):
    """``with progress_bar(label) as progress``: ``progress(done, total)`` draws a tqdm bar on
    stderr when it is a terminal, and nothing elsewhere (a log file, CI).

    Parameters
    ----------
    label : str
        What the bar counts, shown before it.
    unit : str
        The unit of ``done`` and ``total`` (``"run"``, ``"sample"``, ``"task"``).

    Returns
    -------
    contextlib.AbstractContextManager
        Entered, it gives ``progress(done, total)``; left, the bar is closed.

    Examples
    --------
    >>> from passivearm.experiments import SweepSpec, sweep
    >>> with progress_bar("sweep") as progress:
    ...     table = sweep(SweepSpec("step", {"payload": (0.0, 0.5)}, runs=4), engine="serial", progress=progress)
    >>> len(table)
    4
    """
    for name, text in (("label", label), ("unit", unit)):
        if not isinstance(text, str) or not text.strip():
            raise ConfigurationError(f"{name} must be a non-empty text, got {text!r}")
    return _bar(label, unit)


@contextlib.contextmanager
def _bar(label: str, unit: str):
    from tqdm import tqdm

    with tqdm(desc=label, unit=unit, file=sys.stderr, leave=False, disable=None) as bar:  # None: off when not a tty
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        yield progress
