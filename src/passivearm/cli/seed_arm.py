"""The commands on the seed's two-link arm: its experiments, and what goes beyond them."""

from __future__ import annotations

import time

from ..bench import report
from ..experiments import coupling_summary, robustness_sweep, robustness_table, step_scenario, track_scenario
from ..experiments import write_robustness
from ..report import markdown_table
from ._common import (
    CONTROLLED, DURATION, ELBOW, ENGINE, FAULT, GIF, LAM, OUT, PAYLOAD, SEED, SENSING, START_XY, TARGET, Arg, _bar,
    _finite, _lines, _nonnegative, _out_dir, _positive, _show, _stopped, _variant, _wrote, command,
)


@command("coupling", "coupling torque and singularity measure of the seed's arm at one posture",
         Arg("--x", type=_finite, default=START_XY[0], help="tip x [m] (default %(default)s)"),
         Arg("--y", type=_finite, default=START_XY[1], help="tip y [m] (default %(default)s)"),
         ELBOW(help="elbow posture (default down: psi > 0)"), PAYLOAD(help="tip payload [kg]"),
         Arg("--acc", type=_finite, default=1.0, help="desired acceleration of the controlled coordinate [m/s^2]"))
def _coupling(args) -> int:
    _lines(coupling_summary(args.x, args.y, elbow=args.elbow, payload=args.payload, acceleration=args.acc))
    return 0


#: What ``step`` and ``track`` take besides their reference.
RUN = (CONTROLLED(default=None, required=True, help="the controlled tip coordinate"), DURATION(type=_nonnegative), LAM, PAYLOAD, SENSING(), ENGINE, ELBOW,
       SEED(help="noise seed of the realistic variant (0 to 2**32 - 1)"), OUT("results/run"), GIF, FAULT)


@command("step", "the seed's Fig. 5: step response from x = 0.4 m, y = 0 at rest",
         TARGET(required=True, help="target of the controlled coordinate [m]"), RUN)
def _step(args) -> int:
    return _scenario(args, "step", lambda **common: step_scenario(args.controlled, args.target, **common))


@command("track", "the seed's Fig. 6: triangle reference (constant velocity up, then down)",
         Arg("--amplitude", type=_finite, default=0.05, help="peak change of the controlled coordinate [m]"),
         Arg("--rise", type=_positive, default=1.0, help="time of the constant-velocity rise [s]"), RUN)
def _track(args) -> int:
    return _scenario(args, "track", lambda **common: track_scenario(args.controlled, amplitude=args.amplitude,
                                                                    rise=args.rise, **common))


def _scenario(args, name: str, scenario) -> int:
    """``step`` and ``track``: the scenario with the common options, its summary, ``trajectory.csv``
    and ``<name>.png``; exit 3 if it stopped."""
    out = _out_dir(args.out)
    with _bar(name, unit="sample") as bar:
        run = scenario(duration=args.duration, lam=args.lam, payload=args.payload, variant=_variant(args),
                       engine=args.engine, elbow=args.elbow, seed=args.seed, faults=args.fault, progress=bar)
    _show(run, out, f"{name}.png", gif=args.gif)
    return _stopped(run.result)


@command("reproduce", "every experiment of the seed: figures, metrics.json, report.html", OUT("results"),
         Arg("--quick", action="store_true", help="a short configuration (fewer runs, shorter, coarser)"),
         Arg("--quiet", action="store_true", help="no progress lines"))
def _reproduce(args) -> int:
    from ..experiments.reproduce import FULL, QUICK, reproduce  # these three bring matplotlib: imported when run
    from ..experiments.switching_adaptive import TASKS

    out, start = _out_dir(args.out), time.perf_counter()
    with _bar("reproduce", unit="task") as bar:  # a progress bar on a terminal only
        metrics = reproduce(out, config=QUICK if args.quick else FULL, progress=None if args.quiet else bar,
                            extra=TASKS)
    print(markdown_table(metrics))
    print(f"wrote {out / 'report.html'}, {out / 'metrics.json'} and the figures in {time.perf_counter() - start:.1f} s")
    return 0


@command("robustness", "the seed's step on plants that differ from the model (payload, mass scale)", CONTROLLED,
         TARGET, Arg("--payloads", nargs="+", type=_nonnegative, default=[0.0, 0.25, 0.5, 1.0], help="tip payloads [kg]"),
         Arg("--scales", nargs="+", type=_positive, default=[0.8, 1.0, 1.2], help="plant mass/inertia/friction scales"),
         DURATION, SENSING("the realistic sensors and actuators"), OUT("results/robustness"))
def _robustness(args) -> int:
    out = _out_dir(args.out)
    with _bar("robustness") as bar:
        rows = robustness_sweep(args.controlled, args.target, payloads=args.payloads, scales=args.scales,
                                duration=args.duration, variant=_variant(args), progress=bar)
    _lines(robustness_table(rows))
    _wrote(write_robustness(rows, out, controlled=args.controlled))
    return 0


# No choices= here: argparse 3.11 checks an empty list against them and refuses it.
@command("bench", "speed ratios measured in one process (coupling law, loop, PTP study)",
         Arg("sections", nargs="*", metavar="{coupling,loop,ptp}", help="which measurements (default all)"))
def _bench(args) -> int:
    _lines(report(args.sections))
    return 0


@command("switch", "beyond the seed: reach y across a dynamic singular point by switching coordinates",
         Arg("--goal-y", type=_finite, default=0.2, help="goal of y [m] from x = 0.4 m, y = 0 (default 0.2)"),
         Arg("--candidates", nargs="+", default=["q:psi", "q:phi", "x"],
             help="coordinates the planner may switch to (default q:psi q:phi x)"), OUT("results/switch"))
def _switch(args) -> int:
    from ..experiments.switching_adaptive import switching_scenario

    out = _out_dir(args.out)
    run = switching_scenario(args.goal_y, candidates=tuple((name,) for name in args.candidates))
    _show(run, out)
    return 0


@command("adapt", "beyond the seed: identify the tip payload online during a step", CONTROLLED,
         PAYLOAD(default=0.5, help="true, unmodelled payload [kg] (default 0.5)"), DURATION, SENSING(), SEED,
         OUT("results/adapt"))
def _adapt(args) -> int:
    from ..experiments.switching_adaptive import adaptive_scenario

    out = _out_dir(args.out)
    run = adaptive_scenario(args.controlled, payload=args.payload, duration=args.duration, variant=_variant(args),
                            seed=args.seed)
    _show(run, out)
    return 0
