"""Atomic file output: write under a temporary name in the same folder, rename when complete."""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile

#: Every path completed by :func:`atomic_path` in this process, in order (the command line's manifest).
WRITTEN: list = []


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path next to ``path``; on success it is renamed to ``path``, else removed.

    The file gets the permissions an ordinary ``open(path, "w")`` would give (0666 less the umask),
    not the private 0600 of a temporary file.
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    try:
        yield pathlib.Path(temporary)
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
        WRITTEN.append(path.resolve())
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
