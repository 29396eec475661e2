"""``passivearm sweep``: a scenario over many runs."""

from __future__ import annotations

import functools
import sys
import time

from .._signals import Interrupted, exit_status
from ..errors import ConfigurationError
from ..experiments.sweep import SweepSpec, SweepStopped, auto_engine, parse_vary, summary, sweep, write_figure
from ..experiments.sweep.spec import scenario_settings
from ._common import (
    ENGINE, GUARD, OUT, PAYLOAD, SEED, SENSING, START, TARGET, Arg, OneOf, _arm_file, _bar, _by, _finite, _lines,
    _nonnegative, _out_dir, _parsed, _positive, _start, _variant, _whole, command,
)


@command("sweep", "a scenario over many runs: random or grid parameters, one row of metrics each",
         Arg("scenario", choices=("step", "track", "ptp", "move"),
             help="the seed arm's step, track or ptp, or a move of your URDF arm (--urdf ...)"),
         Arg("--vary", action="append", type=_parsed(functools.partial(parse_vary, grid=True)), default=[],
             metavar="NAME=LOW:HIGH", help="a parameter drawn uniformly from LOW to HIGH (with --grid: V1,V2,... or "
             "LOW:HIGH:STEPS); payload [kg], mass-scale, passive-friction [N m], lam [1/s], target [m], amplitude [m]"),
         Arg("--runs", type=_whole(1, 10**7), default=100, help="random runs (default 100)"),
         Arg("--grid", action="store_true", help="every combination of the --vary values, once"),
         SEED(help="the sweep's seed: run i is seeded by (seed, i)"),
         Arg("--controlled", nargs="+", default=None, help="step/track: x or y (default y); move: the URDF arm's r "
             "coordinates"),
         Arg("--to", nargs="+", type=_finite, default=None, help="move: goals of the controlled coordinates"),
         START(help="move: start joint positions [rad] (default zero where the limits allow, else mid-range)"),
         Arg("--hold", type=_nonnegative, default=None, help="move: time held at the goal [s] (default 0.5)"),
         GUARD(default=None, help="move: stop below this |singularity measure| (1e-3)"),
         TARGET(help="step target [m] (default 0.05 for y, 0.45 for x)"),
         Arg("--amplitude", type=_finite, default=None, help="track: triangle height [m] (default 0.05)"),
         Arg("--goal", nargs=2, type=_finite, metavar=("PHI", "PSI"), help="ptp: joint goal [rad]"),
         Arg("--duration", type=_positive, default=None, help="step/track: run length [s] (default 3)"),
         Arg("--lam", type=_positive, default=None, help="triple pole [1/s] (default 10; ptp 12)"),
         PAYLOAD(default=None, help="unmodelled tip payload [kg] when not varied"), SENSING(), ENGINE,
         Arg("--supervised", action="store_true", help="step/track/ptp: run the fault supervisor too (the Python "
             "loop; default unsupervised, compiled)"),
         OneOf(Arg("--workers", type=_whole(1, 4096), default=None, help="start a Dask LocalCluster of N worker "
                   "processes (default: threads over the compiled engine, else a process pool for 16 runs or more, "
                   "else this process)"),
               Arg("--scheduler", metavar="ADDRESS", help="run on a Dask cluster: its scheduler's address"),
               Arg("--serial", action="store_true", help="run in this process, one run after another"),
               Arg("--processes", action="store_true", help="a local process pool (for runs the compiled engine does "
                   "not take: move, --supervised, --hardware)")),
         Arg("--chunk-size", type=_whole(1, 10**6), default=None, help="runs per task and per chunk file"),
         Arg("--resume", action="store_true", help="continue the interrupted sweep in --out"),
         Arg("--format", choices=("parquet", "csv"), default="parquet", help="table format (default parquet)"),
         OUT("results/sweep"), arm="optional")
def _sweep(args) -> int:
    spec, out = _sweep_spec(args), _out_dir(args.out)
    executor = ("serial" if args.serial else "processes" if args.processes
                else "dask" if args.workers or args.scheduler else auto_engine(spec))
    print(f"{args.scenario} sweep: {spec.total} runs over {', '.join(spec.vary) or 'noise seeds only'} "
          f"({'grid' if spec.grid else 'random'}, seed {spec.seed}); "
          f"{'Dask at ' + args.scheduler if args.scheduler else executor}")
    start = time.perf_counter()
    try:
        with _bar("sweep") as bar:
            table = sweep(spec, out, engine=executor, workers=args.workers, scheduler=args.scheduler,
                          chunk_size=args.chunk_size, resume=args.resume, progress=bar, table_format=args.format)
    except SweepStopped as exc:
        print(f"passivearm: stopped: {exc}", file=sys.stderr)
        return 3
    except (KeyboardInterrupt, Interrupted) as exc:
        kept = len(list((out / "chunks").glob("chunk-*.parquet")))
        print(f"passivearm: interrupted{_by(exc)}; {kept} finished chunks kept in {out / 'chunks'}; "
              f"the same command with --resume continues", file=sys.stderr)
        return exit_status(exc)
    _lines(summary(table, args.scenario, time.perf_counter() - start))
    write_figure(table, spec, out / "sweep.png")
    print(f"wrote {out / f'sweep.{args.format}'} and {out / 'sweep.png'}")
    return 0


def _sweep_spec(args):
    """The sweep the options describe (its arm checked here, in one line, before any worker starts)."""
    vary = dict(args.vary)
    if len(vary) != len(args.vary):
        raise ConfigurationError("--vary names a parameter twice")
    if args.scenario == "move":
        move = _move_settings(args)
    else:  # refused by scenario_settings when given
        move = {"urdf": args.urdf, "to": args.to, "start": args.start} if args.urdf or args.to or args.start else None
    settings = scenario_settings(args.scenario, controlled=None if args.scenario == "move" else args.controlled,
                                 variant=_variant(args).name, duration=args.duration, engine=args.engine, lam=args.lam,
                                 payload=args.payload, supervised=args.supervised, target=args.target,
                                 amplitude=args.amplitude, goal=args.goal, move=move)
    return SweepSpec(args.scenario, vary, runs=args.runs, seed=args.seed, grid=args.grid, settings=settings)


def _move_settings(args) -> dict:
    """A move sweep's arm (checked here, loaded once) and move, as settings every worker reloads."""
    if not args.urdf or not args.controlled:
        raise ConfigurationError("a move sweep needs --urdf, --passive, --tip and --controlled")
    arm_file = _arm_file(args)
    return {**arm_file.settings(), "controlled": list(args.controlled), "to": list(args.to or ()),
            "start": [float(v) for v in _start(args, arm_file.load())], "hold": args.hold, "guard": args.guard}
