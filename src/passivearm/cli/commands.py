"""The commands, each declared beside its handler: the seed's experiments and what goes beyond
them, point-to-point positioning, moves and singularity maps of your own arm (URDF, xacro, MJCF),
and sweeps of a scenario over many runs."""

from __future__ import annotations

import functools
import pathlib
import time

from .._words import PLANNERS
from ..errors import ConfigurationError
from ..progress import progress_bar
from ..report import markdown_table
from ._common import (
    CONTROLLED, DURATION, ELBOW, ENGINE, FAULT, GIF, GUARD, LAM, OUT, PAYLOAD, SEED, SENSING, START, START_XY,
    TARGET, Arg, OneOf, _arm_file, _finite, _lines, _nonnegative, _parsed, _positive, _show,
    _start, _stopped, _variant, _whole, _wrote, command, later,
)
# Each handler imports the library it runs: --help loads no physics.

# -- the seed's arm --------------------------------------------------------------------------------

@command("coupling", "coupling torque and singularity measure of the seed's arm at one posture",
         Arg("--x", type=_finite, default=START_XY[0], help="tip x [m] (default %(default)s)"),
         Arg("--y", type=_finite, default=START_XY[1], help="tip y [m] (default %(default)s)"),
         ELBOW(help="elbow posture (default down: psi > 0)"), PAYLOAD(help="tip payload [kg]"),
         Arg("--acc", type=_finite, default=1.0, help="desired acceleration of the controlled coordinate [m/s^2]"))
def _coupling(args) -> int:
    from ..experiments.scenarios import coupling_summary
    _lines(coupling_summary(args.x, args.y, elbow=args.elbow, payload=args.payload, acceleration=args.acc))
    return 0


#: What ``step`` and ``track`` take besides their reference.
RUN = (CONTROLLED(default=None, required=True, help="the controlled tip coordinate"), DURATION(type=_nonnegative),
       LAM, PAYLOAD, SENSING(), ENGINE, ELBOW, SEED(help="noise seed of the realistic variant (0 to 2**32 - 1)"),
       OUT("results/run"), GIF, FAULT)


@command("step", "the seed's Fig. 5: step response from x = 0.4 m, y = 0 at rest",
         TARGET(required=True, help="target of the controlled coordinate [m]"), RUN)
def _step(args) -> int:
    from ..experiments.scenarios import step_scenario
    return _scenario(args, "step", functools.partial(step_scenario, args.controlled, args.target))


@command("track", "the seed's Fig. 6: triangle reference (constant velocity up, then down)",
         Arg("--amplitude", type=_finite, default=0.05, help="peak change of the controlled coordinate [m]"),
         Arg("--rise", type=_positive, default=1.0, help="time of the constant-velocity rise [s]"), RUN)
def _track(args) -> int:
    from ..experiments.scenarios import track_scenario
    return _scenario(args, "track", functools.partial(track_scenario, args.controlled, amplitude=args.amplitude,
                                                      rise=args.rise))


def _scenario(args, name: str, scenario) -> int:
    """``step`` and ``track`` with the options of :data:`RUN`: the summary, ``trajectory.csv``, ``<name>.png``."""
    with progress_bar(name, unit="sample") as bar:
        run = scenario(duration=args.duration, lam=args.lam, payload=args.payload, variant=_variant(args),
                       engine=args.engine, elbow=args.elbow, seed=args.seed, faults=args.fault, progress=bar)
    _show(run, args.out, f"{name}.png", gif=args.gif)
    return _stopped(run.result)


@command("reproduce", "every experiment of the seed: figures, metrics.json, report.html", OUT("results"),
         Arg("--quick", action="store_true", help="a short configuration (fewer runs, shorter, coarser)"),
         Arg("--quiet", action="store_true", help="no progress lines"))
def _reproduce(args) -> int:
    from ..experiments.reproduce import FULL, QUICK, reproduce  # these three bring matplotlib: imported when run
    from ..experiments.switching_adaptive import TASKS
    out, start = args.out, time.perf_counter()
    with progress_bar("reproduce", unit="task") as bar:  # a progress bar on a terminal only
        metrics = reproduce(out, config=QUICK if args.quick else FULL, progress=None if args.quiet else bar, extra=TASKS)
    print(markdown_table(metrics))
    print(f"wrote {out / 'report.html'}, {out / 'metrics.json'} and the figures in {time.perf_counter() - start:.1f} s")
    return 0


@command("robustness", "the seed's step on plants that differ from the model (payload, mass scale)", CONTROLLED,
         TARGET, Arg("--payloads", nargs="+", type=_nonnegative, default=[0.0, 0.25, 0.5, 1.0], help="tip payloads [kg]"),
         Arg("--scales", nargs="+", type=_positive, default=[0.8, 1.0, 1.2], help="plant mass/inertia/friction scales"),
         DURATION, SENSING("the realistic sensors and actuators"), OUT("results/robustness"))
def _robustness(args) -> int:
    from ..experiments.robustness import robustness_sweep, robustness_table, write_robustness
    with progress_bar("robustness") as bar:
        rows = robustness_sweep(args.controlled, args.target, payloads=args.payloads, scales=args.scales,
                                duration=args.duration, variant=_variant(args), progress=bar)
    _lines(robustness_table(rows))
    _wrote(write_robustness(rows, args.out, controlled=args.controlled))
    return 0


# No choices= here: argparse 3.11 checks an empty list against them and refuses it.
@command("bench", "speed ratios measured in one process (coupling law, loop, PTP study)",
         Arg("sections", nargs="*", metavar="{coupling,loop,ptp}", help="which measurements (default all)"))
def _bench(args) -> int:
    from ..bench import report
    _lines(report(args.sections))
    return 0


@command("switch", "beyond the seed: reach y across a dynamic singular point by switching coordinates",
         Arg("--goal-y", type=_finite, default=0.2, help="goal of y [m] from x = 0.4 m, y = 0 (default 0.2)"),
         Arg("--candidates", nargs="+", default=["q:psi", "q:phi", "x"], help="coordinates the planner may switch to "
             "(default q:psi q:phi x)"), OUT("results/switch"))
def _switch(args) -> int:
    from ..experiments.switching_adaptive import switching_scenario
    _show(switching_scenario(args.goal_y, candidates=tuple((name,) for name in args.candidates)), args.out)
    return 0


@command("adapt", "beyond the seed: identify the tip payload online during a step", CONTROLLED,
         PAYLOAD(default=0.5, help="true, unmodelled payload [kg] (default 0.5)"), DURATION, SENSING(), SEED,
         OUT("results/adapt"))
def _adapt(args) -> int:
    from ..experiments.switching_adaptive import adaptive_scenario
    _show(adaptive_scenario(args.controlled, payload=args.payload, duration=args.duration, variant=_variant(args),
                            seed=args.seed), args.out)
    return 0


# -- your own arm (and the seed's point-to-point) ------------------------------------------------

@command("ptp", "the seed's point-to-point positioning with brakes (section 2.2, Fig. 2)",
         OneOf((Arg("--goal", nargs="+", type=_finite, metavar="Q", help="joint goal [rad]: PHI PSI, or one per joint"),
               Arg("--goal-xy", nargs=2, type=_finite, metavar=("X", "Y"), help="tip goal [m] (by inverse kinematics)"))),
         ELBOW(help="elbow posture for --goal-xy (default down: psi > 0)"), SENSING(),
         Arg("--runs", type=_whole(1, 100_000), default=1, help="repeat N times with other noise seeds, 1 to 100000 "
             "(100 realistic runs take seconds; the most, hours)"),
         PAYLOAD, ENGINE, SEED(help="noise seed of the first run (0 to 2**32 - 1)"),
         Arg("--supervised", action="store_true", help="with --runs: supervise the repeated runs too"),
         OUT("results/ptp"), GIF, START(help="the URDF arm's start [rad] (default its home: zero or mid-range)"),
         Arg("--drive", nargs="+", metavar="JOINT", help="active joints that drive the passive ones (default: by margin)"),
         Arg("--planner", choices=PLANNERS, default="auto", help="periods: the seed's three periods; optimal: the "
             "passive joints swing on an optimal coupled motion (CasADi/IPOPT; for passive joints that carry gravity, "
             "URDF arms); auto (default): periods where feasible, else optimal"), FAULT, arm="optional")
def _ptp(args) -> int:
    from ..experiments.ptp import make_arm_ptp_plan, make_ptp_plan, ptp_repeatability, run_plan, write_repeatability
    out, variant = args.out, _variant(args)
    if args.urdf:  # the plan on the URDF arm, or on the seed's (a joint or a tip goal)
        if args.goal is None and args.goal_xy is None:
            raise ConfigurationError("--urdf needs --goal Q [Q ...] or --goal-xy X Y")
        arm = _arm_file(args).load(allow_underactuated=True)
        plan = make_arm_ptp_plan(arm, _start(args, arm), args.goal, goal_xy=args.goal_xy, variant=variant,
                                 drive=args.drive, planner=args.planner)
    elif args.planner == "optimal" or args.drive:
        raise ConfigurationError("--drive goes with --urdf" if args.drive else "--planner optimal needs a URDF arm "
                                 "(--urdf): the seed's arm is horizontal, its three periods serve")
    else:
        plan = make_ptp_plan(args.goal, goal_xy=args.goal_xy, elbow=args.elbow, variant=variant)
    _lines(plan.summary(variant.name))
    run = run_plan(plan, variant=variant, payload=args.payload, engine=args.engine, seed=args.seed, faults=args.fault)
    _lines(run.summary())
    title = f"{pathlib.Path(args.urdf).name}: point-to-point" if args.urdf else f"point-to-point ({variant.name})"
    written = run.write(out, title=title, spatial=bool(args.urdf), gif=args.gif)
    if args.runs > 1:
        if args.urdf and variant.name == "ideal":
            print("  (ideal runs are identical: use --realistic for a repeatability study)")
        with progress_bar("repeatability") as bar:
            study = ptp_repeatability(plan, runs=args.runs, variant=variant, progress=bar, supervised=args.supervised)
        _lines(study.summary())
        written.append(write_repeatability(study, out / "repeatability.png"))
    _wrote(written)
    return _stopped(run.result)


@command("move", "move r coordinates of your URDF arm along a quintic, passive joints free",
         Arg("--controlled", nargs="+", required=True,
             help="r coordinates: x, y, z (tip position), rx, ry, rz (tip orientation) or q:<joint>"),
         Arg("--to", nargs="+", type=_finite, default=None, help="goals of the controlled coordinates in their order "
             "[m or rad]; rotations take --to-rpy or --to-quat instead, except one alone (a planar arm's rz: its angle)"),
         OneOf((Arg("--to-rpy", nargs=3, type=_finite, metavar=("ROLL", "PITCH", "YAW"), help="the tip's goal "
                   "orientation for rx/ry/rz, URDF roll-pitch-yaw about the base axes [rad] (default: the start's)"),
               Arg("--to-quat", nargs=4, type=_finite, metavar=("W", "X", "Y", "Z"),
                   help="goal orientation as a quaternion, scalar first"))),
         START, Arg("--duration", type=_positive, default=1.0, help="length of the move [s] (default 1)"),
         Arg("--hold", type=_nonnegative, default=0.5, help="time held at the goal afterwards [s]"),
         Arg("--lam", type=_positive, default=8.0, help="triple pole [1/s] (default 8)"), GUARD, PAYLOAD,
         SENSING("encoders (the seed's resolutions), velocity by differences, torque noise, passive friction"), SEED,
         ENGINE, FAULT, OUT("results/move"), arm="required")
def _move(args) -> int:
    from ..experiments.move import move_scenario
    from ..models.rotations import rotation_from_quaternion, rotation_from_rpy
    out, arm = args.out, _arm_file(args).load()
    q0, variant = _start(args, arm), _variant(args)
    orientation = (rotation_from_rpy(*args.to_rpy, name="--to-rpy") if args.to_rpy is not None else
                   rotation_from_quaternion(*args.to_quat, name="--to-quat") if args.to_quat is not None else None)
    run = move_scenario(arm, args.controlled, args.to or [], start=q0, orientation=orientation, duration=args.duration,
                        hold=args.hold, lam=args.lam, guard=args.guard, payload=args.payload, engine=args.engine,
                        faults=args.fault, variant=None if variant.name == "ideal" else variant, seed=args.seed)
    _lines(run.summary(arm, args.engine, args.duration))
    _wrote(run.write(out, arm, guard=args.guard))
    return _stopped(run.result)


@command("singularity-map", "the seed's Fig. 8: dynamic singular points over the workspace",
         Arg("--resolution", type=_whole(1, 10**6), default=None, help="grid points per axis: 3 to 2001 for the "
             "seed's map (default 501), 3 to 401 over two joints of a URDF arm (default 121)"),
         ELBOW(help="posture of the map (default down)"), PAYLOAD(help="tip payload [kg]"), OUT("results/singularity"),
         Arg("--controlled", nargs="+", help="the controlled coordinates of the URDF arm (r of them)"),
         Arg("--joints", nargs=2, metavar=("A", "B"), help="the two joints swept (over their limits, else +-pi)"),
         Arg("--base", nargs="+", type=_finite, help="the other joints' posture [rad] (default home: zero or mid-range)"),
         arm="optional")
def _singularity_map(args) -> int:
    from ..experiments.maps import map_study
    if args.urdf and not (args.controlled and args.joints):
        raise ConfigurationError("--urdf needs --passive, --tip, --controlled and --joints")
    _show(map_study(_arm_file(args).load() if args.urdf else None, args.controlled, args.joints, base=args.base,
                    resolution=args.resolution, elbow=args.elbow, payload=args.payload), args.out)
    return 0


# -- many runs ---------------------------------------------------------------------------------------

@command("sweep", "a scenario over many runs: random or grid parameters, one row of metrics each",
         Arg("scenario", choices=("step", "track", "ptp", "move"),
             help="the seed arm's step, track or ptp, or a move of your URDF arm (--urdf ...)"),
         Arg("--vary", action="append", type=_parsed(functools.partial(later("passivearm.experiments.sweep.spec", "parse_vary"), grid=True)), default=[],
             metavar="NAME=LOW:HIGH", help="a parameter drawn uniformly from LOW to HIGH (with --grid: V1,V2,... or "
             "LOW:HIGH:STEPS); payload [kg], mass-scale, passive-friction [N m], lam [1/s], target [m], amplitude [m]"),
         Arg("--runs", type=_whole(1, 10**7), default=100, help="random runs (default 100)"),
         Arg("--grid", action="store_true", help="every combination of the --vary values, once"),
         SEED(help="the sweep's seed: run i is seeded by (seed, i)"),
         Arg("--controlled", nargs="+", default=None, help="step/track: x or y (default y); move: r coordinates"),
         Arg("--to", nargs="+", type=_finite, default=None, help="move: goals of the controlled coordinates"),
         START(help="move: start joint positions [rad] (default the arm's home: zero or mid-range)"),
         Arg("--hold", type=_nonnegative, default=None, help="move: time held at the goal [s] (default 0.5)"),
         GUARD(default=None, help="move: stop below this |singularity measure| (1e-3)"),
         TARGET(help="step target [m] (default 0.05 for y, 0.45 for x)"),
         Arg("--amplitude", type=_finite, default=None, help="track: triangle height [m] (default 0.05)"),
         Arg("--goal", nargs=2, type=_finite, metavar=("PHI", "PSI"), help="ptp: joint goal [rad]"),
         Arg("--duration", type=_positive, default=None, help="step/track: run length [s] (default 3)"),
         Arg("--lam", type=_positive, default=None, help="triple pole [1/s] (default 10; ptp 12)"),
         PAYLOAD(default=None, help="unmodelled tip payload [kg] when not varied"), SENSING(), ENGINE,
         Arg("--supervised", action="store_true", help="step/track/ptp: run the fault supervisor too"),
         OneOf((Arg("--workers", type=_whole(1, 4096), default=None, help="a Dask LocalCluster of N worker processes "
                   "(default: compiled runs on threads, else a process pool from 16 runs, else this process)"),
               Arg("--scheduler", metavar="ADDRESS", help="run on a Dask cluster: its scheduler's address"),
               Arg("--serial", action="store_true", help="run in this process, one run after another"),
               Arg("--processes", action="store_true", help="a local process pool"))),
         Arg("--chunk-size", type=_whole(1, 10**6), default=None, help="runs per task and per chunk file"),
         Arg("--resume", action="store_true", help="continue the interrupted sweep in --out"),
         Arg("--format", choices=("parquet", "csv"), default="parquet", help="table format (default parquet)"),
         OUT("results/sweep"), arm="optional")
def _sweep(args) -> int:
    from ..experiments.sweep import auto_engine, summary, sweep, write_figure
    spec, out = _sweep_spec(args), args.out  # the folder, created and locked
    engine = ("serial" if args.serial else "processes" if args.processes
              else "dask" if args.workers or args.scheduler else auto_engine(spec))
    via = f"Dask at {args.scheduler}" if args.scheduler else engine
    print(f"{args.scenario} sweep: {spec.total} runs over {', '.join(spec.vary) or 'noise seeds only'} "
          f"({'grid' if spec.grid else 'random'}, seed {spec.seed}); {via}")
    start = time.perf_counter()
    with progress_bar("sweep") as bar:
        table = sweep(spec, out, engine=engine, workers=args.workers, scheduler=args.scheduler,
                      chunk_size=args.chunk_size, resume=args.resume, progress=bar, table_format=args.format)
    _lines(summary(table, args.scenario, time.perf_counter() - start))
    _wrote([out / f"sweep.{args.format}", write_figure(table, spec, out / "sweep.png")])
    return 0


def _sweep_spec(args):
    """The sweep the options describe (a :class:`~passivearm.experiments.sweep.SweepSpec`); a move sweep's
    arm is checked here, loaded once, before any worker starts."""
    from ..experiments.sweep.spec import sweep_spec
    arm_file = _arm_file(args) if args.urdf else None
    start = _start(args, arm_file.load()) if arm_file and args.scenario == "move" else args.start
    return sweep_spec(args.scenario, args.vary, runs=args.runs, seed=args.seed, grid=args.grid, arm_file=arm_file,
                      start=start, variant=_variant(args).name, **{key: getattr(args, key) for key in (
                          "controlled", "to", "hold", "guard", "duration", "engine", "lam", "payload", "supervised",
                          "target", "amplitude", "goal")})
