"""The chunk store: finished chunks written atomically under DIR/chunks, read back on resume."""

from __future__ import annotations

import hashlib
import json
import pathlib
import warnings

from ... import _atomic
from ..._atomic import atomic_path
from ...errors import ConfigurationError
from .spec import SweepSpec


def _chunks(total: int, size: int) -> list[range]:
    return [range(start, min(total, start + size)) for start in range(0, total, size)]


def _chunk_path(out: pathlib.Path, number: int) -> pathlib.Path:
    return out / "chunks" / f"chunk-{number:06d}.parquet"


#: The key of a chunk's Parquet metadata that holds the digest of its content and settings.
DIGEST_KEY = b"passivearm.digest"


def _digest(table, spec: SweepSpec, runs: range) -> str:
    """SHA-256 of a chunk's content (every value, in order, with the column names) and of the
    settings it was run with (the sweep's spec and the chunk's runs)."""
    import pandas as pd

    digest = hashlib.sha256(json.dumps({"spec": spec.as_json(), "runs": [runs.start, runs.stop]},
                                       sort_keys=True).encode())
    digest.update(json.dumps(list(table.columns)).encode())
    digest.update(pd.util.hash_pandas_object(table, index=False).to_numpy().tobytes())
    return digest.hexdigest()


def _write_chunk(out: pathlib.Path, number: int, rows: list[dict], spec: SweepSpec, runs: range) -> None:
    """A finished chunk as Parquet, written atomically, its digest in the file's metadata."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    frame = pd.DataFrame(rows, columns=list(spec.columns))
    table = pa.Table.from_pandas(frame, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), DIGEST_KEY: _digest(frame, spec, runs).encode()})
    with atomic_path(_chunk_path(out, number)) as tmp:
        pq.write_table(table, tmp)


def _read_chunk(path: pathlib.Path, spec: SweepSpec, runs: range) -> list[dict] | None:
    """A finished chunk's rows, or None (with a warning saying why, so that its runs are run
    again) where it does not prove itself: unreadable or truncated, no digest, a digest that its
    content or this sweep's settings do not match (a value edited, a chunk of another sweep)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
        frame = table.to_pandas()
    except (OSError, ValueError, pa.ArrowException) as exc:
        return _rerun(path, runs, f"it is not a readable Parquet file ({' '.join(str(exc).split())[:120]})")
    stored = (table.schema.metadata or {}).get(DIGEST_KEY)
    if stored is None:
        return _rerun(path, runs, "it carries no digest (written by another program, or edited)")
    if list(frame.columns) != list(spec.columns) or stored.decode() != _digest(frame, spec, runs):
        return _rerun(path, runs, "its content or settings do not match its digest (edited, or another sweep's)")
    return frame.to_dict("records")


def _rerun(path: pathlib.Path, runs: range, why: str) -> None:
    warnings.warn(f"{path}: {why}; running its runs {runs.start}..{runs.stop - 1} again", stacklevel=3)
    path.unlink(missing_ok=True)


def _remove_temporaries(out: pathlib.Path) -> None:
    """Files a killed command left under their temporary names (never complete, never listed)."""
    for folder in (out, out / "chunks"):
        _atomic.remove_partials(folder)


def _prepare(out: pathlib.Path, spec: SweepSpec, chunk_size: int, resume: bool) -> None:
    """Write (or, resuming, check) ``out/sweep.json``: a folder holds one sweep."""
    record = {"spec": spec.as_json(), "chunk_size": int(chunk_size)}
    path = out / "sweep.json"
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    _remove_temporaries(out)
    if path.exists():
        saved = json.loads(path.read_text())
        if saved != json.loads(json.dumps(record)):
            raise ConfigurationError(f"{out} holds another sweep (its sweep.json differs); use another folder, "
                                     "or the same options to resume")
        if not resume and any((out / "chunks").glob("chunk-*.parquet")):
            raise ConfigurationError(f"{out} holds a started sweep; add --resume to continue it, or use another folder")
        _atomic.written(path)
        return
    if resume:
        raise ConfigurationError(f"nothing to resume in {out} (no sweep.json)")
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(record, indent=1))
