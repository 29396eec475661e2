"""Monte-Carlo and grid sweeps of a scenario: one row of metrics per run, on one core or a cluster.

A sweep is a scenario of the seed's arm (``"step"``, ``"track"`` or ``"ptp"``) with fixed settings
and parameters that vary from run to run, drawn uniformly from ranges (``runs`` random draws) or
taken on a grid. Run ``i`` draws its parameters and its sensor-noise seed from
``numpy.random.SeedSequence([seed, i])`` alone, so its row is the same whatever the engine, the
number of workers and the chunking. A run that fails (a dynamic singular point, a limit, a fault,
divergence) is a row with its reason, never the end of the sweep.

Rows are computed in chunks; each finished chunk is written at once (atomically, Parquet) under
``DIR/chunks/``, so an interrupted sweep keeps what was done and ``resume=True`` continues it
without redoing a finished chunk. The table ``DIR/sweep.parquet`` (or ``.csv``) is written when
every chunk is in.

Engines: ``"threads"`` (threads of this process over the compiled kernel, which releases the GIL),
``"serial"`` (this process), ``"processes"`` (a local process pool, for runs the compiled engine
does not take), ``"auto"`` (the default: threads where the runs are compiled, a process pool for
sixteen or more runs of the Python loop, else serial: threads over the Python loop only contend
for the GIL) and ``"dask"`` (``dask.distributed``: ``scheduler=ADDRESS`` connects
to a running cluster, otherwise a ``LocalCluster`` of ``workers`` processes on the loopback address
is started for the sweep).

Modules, one job each: ``spec`` (what a sweep is), ``runners`` (one run, a chunk), ``store`` (the
chunk files), ``executors`` (threads, processes, Dask); this package runs a sweep and draws it.
"""

from __future__ import annotations

import math
import os
import pathlib

import numpy as np

from ... import _atomic, _checks
from ..._atomic import atomic_path
from ..._signals import Interrupted
from ...errors import ConfigurationError
from ..move import check_move
from .executors import SweepStopped, _run_dask, _run_pool, _run_threads, auto_engine
from .runners import _urdf_arm, run_chunk
from .runners import compiled_runs as compiled_runs
from .runners import run_one as run_one
from .spec import COMMON_COLUMNS as COMMON_COLUMNS
from .spec import ENGINES, SweepSpec, variant_name
from .spec import METRIC_COLUMNS as METRIC_COLUMNS
from .spec import PARAMETERS as PARAMETERS
from .spec import PRIMARY as PRIMARY
from .spec import SCENARIOS as SCENARIOS
from .spec import parse_vary as parse_vary
from .store import _chunk_path, _chunks, _prepare, _read_chunk, _write_chunk


def sweep(spec: SweepSpec, out=None, *, engine: str = "auto", workers: int | None = None,
          scheduler: str | None = None, chunk_size: int | None = None, resume: bool = False, progress=None,
          table_format: str = "parquet"):
    """Run a sweep and collect its table.

    Parameters
    ----------
    spec : SweepSpec
        What to run.
    out : str or pathlib.Path, optional
        Folder for the chunks, ``sweep.json`` and the table; without it nothing is written (and
        nothing can be resumed).
    engine : {"auto", "serial", "threads", "processes", "dask"}
        Where the runs go (results are identical on every engine): chosen by :func:`auto_engine`,
        this process, threads of this process (the compiled kernel releases the GIL; the Python
        around it does not), a local process pool, or Dask.
    workers : int, optional
        Processes of the pool or of the ``LocalCluster`` (default: the CPUs).
    scheduler : str, optional
        Address of a running Dask scheduler (``engine="dask"``; then ``workers`` is not used).
    chunk_size : int, optional
        Runs per task and per chunk file (default: about four tasks per worker, 5 to 200 runs).
    resume : bool
        Continue the sweep in ``out``: finished chunks are read, not run again.
    progress : callable, optional
        ``progress(done, total)`` in runs, as chunks complete.
    table_format : {"parquet", "csv"}
        Format of ``out/sweep.<format>``.

    Returns
    -------
    pandas.DataFrame
        One row per run, ordered by run index, with the columns of ``spec.columns``.

    Raises
    ------
    ConfigurationError
        A bad engine, a resume without ``out`` or of a different sweep, a folder that holds another sweep.
    SweepStopped
        A worker process died; the finished chunks are on disk.
    KeyboardInterrupt, passivearm.Interrupted
        Ctrl-C or a termination signal; with ``out``, a note says how many finished chunks are kept.
    """
    import pandas as pd

    engine, workers, chunk_size = _checked(spec, out, engine, workers, chunk_size, resume, table_format)
    total = spec.total
    chunks = _chunks(total, chunk_size)
    out = None if out is None else pathlib.Path(out)
    done = _finished_chunks(out, spec, chunks, chunk_size, resume)
    todo = [number for number in range(len(chunks)) if number not in done]
    finished = sum(len(chunks[n]) for n in done)
    if progress:
        progress(finished, total)

    def collect(number, rows):
        nonlocal finished
        if out is not None:
            _write_chunk(out, number, rows, spec, chunks[number])
        done[number] = rows
        finished += len(rows)
        if progress:
            progress(finished, total)

    try:
        _execute(spec, chunks, todo, engine, workers, scheduler, collect)
    except (KeyboardInterrupt, Interrupted) as exc:
        if out is not None:
            exc.add_note(f"{len(done)} finished chunks kept in {out / 'chunks'}; resume=True (--resume) continues")
        raise
    except SweepStopped as exc:
        raise SweepStopped(f"{exc}; {finished} of {total} runs kept" + (f" in {out / 'chunks'}; resume=True "
                           "(--resume) continues" if out is not None else ""), finished) from None
    rows = [row for number in sorted(done) for row in done[number]]
    table = pd.DataFrame(rows, columns=list(spec.columns)).sort_values("run", kind="stable").reset_index(drop=True)
    if out is not None:
        path = out / f"sweep.{table_format}"
        with atomic_path(path) as tmp:
            table.to_parquet(tmp, index=False) if table_format == "parquet" else table.to_csv(tmp, index=False)
    return table


def _checked(spec, out, engine, workers, chunk_size, resume, table_format):
    """The sweep's arguments checked: ``(engine, workers, chunk_size)`` with the defaults filled in."""
    _checks.instance(spec, SweepSpec, "spec")
    if engine not in ENGINES:
        raise ConfigurationError(f"unknown engine {engine!r}; valid ones are {list(ENGINES)}")
    if chunk_size is not None:
        chunk_size = _checks.integer(chunk_size, "chunk_size", low=1)
    if engine == "auto":
        engine = auto_engine(spec)
    if table_format not in ("parquet", "csv"):
        raise ConfigurationError(f"table_format must be 'parquet' or 'csv', got {table_format!r}")
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise ConfigurationError(f"workers must be a positive whole number, got {workers!r}")
    if resume and out is None:
        raise ConfigurationError("resume needs the folder of the interrupted sweep (out)")
    if spec.scenario == "move":  # input every run would refuse is bad input, not a sweep of refusals
        settings = spec.settings
        check_move(_urdf_arm(settings), tuple(settings.get("controlled") or ()), list(settings.get("to") or ()),
                   start=settings.get("start"))
    workers = int(workers or os.cpu_count() or 1)
    if chunk_size is None:  # about four tasks per worker
        chunk_size = max(5, min(200, math.ceil(spec.total / (4 * workers))))
    return engine, workers, int(chunk_size)


def _finished_chunks(out, spec, chunks, chunk_size, resume) -> dict:
    """The chunks already on disk in ``out`` (a resumed sweep), by number; the folder prepared."""
    done: dict[int, list[dict]] = {}
    if out is None:
        return done
    _prepare(out, spec, chunk_size, resume)
    for number in range(len(chunks)):
        path = _chunk_path(out, number)
        if path.exists():
            rows = _read_chunk(path, spec, chunks[number])
            if rows is not None:
                done[number] = rows
                _atomic.written(path)  # still part of this folder's output
    return done


def _execute(spec, chunks, todo, engine, workers, scheduler, collect) -> None:
    """The chunks ``todo`` on ``engine``, each finished one handed to ``collect(number, rows)``."""
    if engine == "serial" or not todo:
        for number in todo:
            collect(number, run_chunk(spec, chunks[number]))
    elif engine == "threads":
        _run_threads(spec, chunks, todo, workers, collect)
    elif engine == "processes":
        _run_pool(spec, chunks, todo, workers, collect)
    else:
        _run_dask(spec, chunks, todo, workers, scheduler, collect)


def write_figure(table, spec: SweepSpec, path) -> pathlib.Path:
    """``sweep_figure`` of the scenario's main metric, saved atomically to ``path``.

    Parameters
    ----------
    table : pandas.DataFrame
        The sweep's table.
    spec : SweepSpec
    path : str or pathlib.Path

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ...viz import save, sweep_figure

    metric, scale, unit = PRIMARY[spec.scenario]
    settings = spec.settings
    what = {"step": f"step of {settings.get('controlled', 'y')}", "track": f"tracking of {settings.get('controlled', 'y')}",
            "ptp": "point-to-point, passive joint",
            "move": f"move of {', '.join(settings.get('controlled') or ())} on {pathlib.Path(str(settings.get('urdf'))).name}"}[spec.scenario]
    variant = variant_name(settings)
    title = f"{what} ({variant}): {spec.total} runs" + (f" over {', '.join(spec.vary)}" if spec.vary else "")
    labels = {name: f"{name} [{PARAMETERS[name][0]}]" for name in spec.vary}
    return save(sweep_figure(table, metric, parameters=tuple(spec.vary), scale=scale, unit=unit, title=title,
                             labels=labels), path)


#: The reading-side column of each primary metric (what the encoders see).
MEASURED = {"final_error": "measured_error", "rms_error": "measured_rms_error", "passive_error": "measured_passive_error"}


def summary(table, scenario: str, elapsed: float) -> list[str]:
    """The sweep in a few lines: how many runs, how fast, the primary metric's median and 10th-90th
    percentiles (true and as the encoders read it), and why runs stopped.

    Parameters
    ----------
    table : pandas.DataFrame
        The sweep's table.
    scenario : str
        One of :data:`SCENARIOS`.
    elapsed : float
        Wall time of the sweep [s].

    Returns
    -------
    list of str
    """
    if scenario not in PRIMARY:
        raise ConfigurationError(f"scenario must be one of {sorted(PRIMARY)}, got {scenario!r}")
    metric, scale, unit = PRIMARY[scenario]
    finished = table[(table["stopped"] == "") & np.isfinite(table[metric])]
    lines = [f"  {len(table)} runs in {elapsed:.1f} s ({elapsed / max(1, len(table)) * 1e3:.1f} ms a run), "
             f"{len(table) - len(finished)} stopped early"]
    for column in (metric, MEASURED.get(metric)) if len(finished) else ():
        values = finished[column].to_numpy() * scale if column in finished else np.array([])
        values = values[np.isfinite(values)]
        if values.size:
            p10, median, p90 = np.percentile(values, [10, 50, 90])
            what = " (as the encoders see it)" if column != metric else ""
            lines.append(f"  {column}{what}: median {median:.4g} {unit}, 10 % {p10:.4g}, 90 % {p90:.4g} {unit}")
    for reason, count in table.loc[table["stopped"] != "", "stop_kind"].value_counts().items():
        lines.append(f"  stopped ({reason}): {count} runs")
    return lines
