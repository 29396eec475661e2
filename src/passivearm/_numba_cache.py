"""numba's on-disk cache, kept honest where a kernel compiles in functions of other files.

numba keys a cached kernel on its own source file alone. A kernel that calls jitted functions of
another module has their code compiled into it, so an edit there would leave a stale kernel in
the cache. :func:`drop_stale` removes a module's cached kernels when any of the sources it
compiles in has changed (a digest of them is kept beside the cache).
"""

from __future__ import annotations

import hashlib
import pathlib


def drop_stale(module_file: str, sources) -> None:
    """Remove ``module_file``'s cached numba kernels unless ``sources`` are unchanged since they were cached.

    Parameters
    ----------
    module_file : str
        ``__file__`` of the module whose kernels are cached (``<stem>.*.nbi`` / ``.nbc`` in its
        ``__pycache__``).
    sources : sequence of str or pathlib.Path
        Every source file compiled into those kernels, the module's own included.
    """
    here = pathlib.Path(module_file)
    digest = hashlib.sha256(b"".join(pathlib.Path(path).read_bytes() for path in sources)).hexdigest()
    folder = here.parent / "__pycache__"
    stamp = folder / f"{here.stem}.sources"
    try:
        if stamp.exists() and stamp.read_text() == digest:
            return
        for cached in folder.glob(f"{here.stem}.*.nb[ic]"):
            cached.unlink(missing_ok=True)
        folder.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only install: numba keeps its cache elsewhere (and the sources do not change)
        pass
