"""Atomic file output: write under a temporary name in the same folder, rename when complete."""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile

#: The manifests being kept: while :func:`recording` is active, every path :func:`atomic_path`
#: completes (or :func:`written` names) is appended to the innermost one. Outside one nothing is
#: kept (a notebook that runs a thousand studies holds no list of a thousand paths).
_MANIFESTS: list = []


@contextlib.contextmanager
def recording():
    """Keep the paths completed inside the block (one command's manifest).

    Yields
    ------
    list of pathlib.Path
        Filled as files are completed, in order.
    """
    paths: list = []
    _MANIFESTS.append(paths)
    try:
        yield paths
    finally:
        _MANIFESTS.remove(paths)


def written(path) -> None:
    """Count ``path`` as written by the command being recorded (a file it keeps from before, say)."""
    if _MANIFESTS:
        _MANIFESTS[-1].append(pathlib.Path(path).resolve())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: What the name of a file being written carries until it is complete (``.NAME.partial-XXXXXXXX.csv``).
PARTIAL = ".partial-"


def remove_partials(folder) -> list:
    """Remove the files a killed command left under their temporary names in ``folder`` (never
    complete, never listed); call it only with the folder locked (:func:`output_folder`).

    Returns
    -------
    list of pathlib.Path
        The files removed.
    """
    removed = []
    for path in pathlib.Path(folder).glob(f".*{PARTIAL}*"):
        if path.is_file() and not path.is_symlink():
            path.unlink()
            removed.append(path)
    return removed


def partial_name(path) -> pathlib.Path:
    """A new temporary name next to ``path`` for a file written over time (:func:`complete` renames it)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.stem}{PARTIAL}", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    return pathlib.Path(temporary)


def complete(temporary, path) -> None:
    """Give the finished ``temporary`` an ordinary file's permissions and rename it to ``path``."""
    os.chmod(temporary, 0o666 & ~_umask())
    os.replace(temporary, path)
    written(path)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path next to ``path``; on success it is renamed to ``path``, else removed.

    The file gets the permissions an ordinary ``open(path, "w")`` would give (0666 less the umask),
    not the private 0600 of a temporary file.
    """
    temporary = partial_name(path)
    try:
        yield temporary
        complete(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


@contextlib.contextmanager
def output_folder(path, name: str = "out"):
    """The folder ``path`` for one writer: created if missing (an unwritable path fails here, before
    any work), and locked for the block (two commands writing one folder would mix their files).
    A folder the block created is removed again if the block fails before writing to it.

    Parameters
    ----------
    path : str or pathlib.Path
    name : str
        What the folder is called in messages (an option's name, say).

    Yields
    ------
    pathlib.Path

    Raises
    ------
    ConfigurationError
        ``path`` is empty, or another process holds the folder.
    OSError
        The folder cannot be created or written.
    """
    import fcntl

    from .errors import ConfigurationError

    if not path or not str(path).strip():
        raise ConfigurationError(f"{name} is empty (an unset shell variable?); name the output folder")
    out = pathlib.Path(path)
    created = _missing_ancestors(out)  # the folders this command makes, deepest first
    try:
        out.mkdir(parents=True, exist_ok=True)
        tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-").close()
        lock = os.open(out, os.O_RDONLY | os.O_DIRECTORY)  # the folder itself is locked: no lock file in it
    except OSError as exc:
        _remove_empty(created)
        raise OSError(f"cannot write to output folder {str(path)!r}: {exc.strerror or exc}") from None
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(lock)
        raise ConfigurationError(f"another passivearm command is writing into {path}; wait for it or use another "
                                 f"folder") from None
    try:
        remove_partials(out)  # a killed command's temporaries: nobody else holds the folder now
        yield out
    except BaseException:
        _remove_empty(created)
        raise
    finally:
        os.close(lock)  # closing releases the lock


def _missing_ancestors(folder: pathlib.Path) -> list:
    """``folder`` and those of its parents that do not exist yet, deepest first."""
    missing = []
    for candidate in (folder, *folder.parents):
        if candidate.exists() or candidate.is_symlink():
            break
        missing.append(candidate)
    return missing


def _remove_empty(folders: list) -> None:
    """Remove the folders (deepest first) that are still empty; stop at the first that is not."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return


#: The file in an output folder that lists what the latest command wrote there.
MANIFEST = ".passivearm-files"


def tidy(written: list) -> None:
    """An output folder holds one command's files: those of an earlier command that this one did
    not write again (``written``, its :func:`recording`) are removed (only files an earlier
    passivearm command listed in the folder's :data:`MANIFEST`; nothing else), and the manifest
    is rewritten."""
    folders = {}
    for path in list(written):
        folders.setdefault(path.parent, set()).add(path.name)
    for folder, names in folders.items():
        manifest = folder / MANIFEST
        earlier = _listed(manifest)
        for name in earlier - names:
            stale = folder / name
            if "/" not in name and stale.is_file():
                stale.unlink()
        with atomic_path(manifest) as temporary:
            temporary.write_text("\n".join(sorted(names)) + "\n")


#: The largest manifest that is read [bytes] (one name a line; a folder of a few runs' files).
MANIFEST_LIMIT = 1 << 20


def _listed(manifest: pathlib.Path) -> set:
    """The names an earlier run listed in ``manifest``: only a small regular UTF-8 file is read (a
    FIFO would hang the command, a link to /dev/zero fill its memory); anything else lists nothing."""
    import stat

    try:
        info = manifest.lstat()
        if not stat.S_ISREG(info.st_mode) or info.st_size > MANIFEST_LIMIT:
            return set()
        return set(manifest.read_text(encoding="utf-8").split("\n")) - {""}
    except (OSError, UnicodeDecodeError):
        return set()
