"""The commands on your own arm (URDF, xacro, MJCF) and the seed's: point-to-point, moves, singularity maps."""

from __future__ import annotations

import pathlib

from ..analysis import joint_singularity_map, singularity_map
from ..errors import ConfigurationError
from ..experiments import make_arm_ptp_plan, make_ptp_plan, move_scenario, ptp_repeatability, run_plan
from ..experiments import write_repeatability
from ..models.rotations import rotation_from_quaternion, rotation_from_rpy
from ..models.two_link import TwoLinkArm
from ..plan.planners import PLANNERS
from ._common import (
    ELBOW, ENGINE, FAULT, GIF, GUARD, MAX_RUNS, OUT, PAYLOAD, SEED, SENSING, START, START_XY, Arg, OneOf, _bar, _finite,
    _lines, _load_arm, _nonnegative, _out_dir, _positive, _start, _stopped, _variant, _whole, _wrote, command,
)

PLANNER_HELP = ("periods: the seed's three periods; optimal: the passive joints swing on an optimal coupled motion "
                "(CasADi/IPOPT; for passive joints that carry gravity, URDF arms); auto (default): periods where "
                "feasible, else optimal")


@command("ptp", "the seed's point-to-point positioning with brakes (section 2.2, Fig. 2)",
         OneOf(Arg("--goal", nargs="+", type=_finite, metavar="Q", help="joint goal [rad]: PHI PSI, or one per URDF joint"),
               Arg("--goal-xy", nargs=2, type=_finite, metavar=("X", "Y"), help="tip goal [m] (by inverse kinematics)")),
         ELBOW(help="elbow posture for --goal-xy (default down: psi > 0)"), SENSING(),
         Arg("--runs", type=_whole(1, MAX_RUNS), default=1,
             help=f"repeat N times with different noise seeds (repeatability), 1 to {MAX_RUNS}"),
         PAYLOAD, ENGINE, SEED(help="noise seed of the first run (0 to 2**32 - 1)"),
         Arg("--supervised", action="store_true", help="with --runs: supervise the repeated runs too (the Python loop "
             "on a process pool; default unsupervised, on the compiled engine for the seed's arm)"),
         OUT("results/ptp"), GIF, START(help="start joint positions of the URDF arm [rad] (default zero where the "
                                             "limits allow, else mid-range)"),
         Arg("--drive", nargs="+", metavar="JOINT",
             help="active joints that drive the passive ones (default: the planner's choice by singularity margin)"),
         Arg("--planner", choices=PLANNERS, default="auto", help=PLANNER_HELP), FAULT, arm="optional")
def _ptp(args) -> int:
    out, variant = _out_dir(args.out), _variant(args)
    plan = _ptp_plan(args, variant)
    _lines(plan.summary(variant.name))
    run = run_plan(plan, variant=variant, payload=args.payload, engine=args.engine, seed=args.seed, faults=args.fault)
    _lines(run.summary())
    title = f"{pathlib.Path(args.urdf).name}: point-to-point" if args.urdf else f"point-to-point ({variant.name})"
    written = run.write(out, title=title, spatial=bool(args.urdf), gif=args.gif)
    if args.urdf and args.runs > 1 and variant.name == "ideal":
        print("  (ideal runs are identical: use --realistic for a repeatability study)")
    if args.runs > 1:
        with _bar("repeatability") as bar:
            study = ptp_repeatability(plan, runs=args.runs, variant=variant, progress=bar, supervised=args.supervised)
        _lines(study.summary())
        written.append(write_repeatability(study, out / "repeatability.png"))
    _wrote(written)
    return _stopped(run.result)


def _ptp_plan(args, variant):
    """The plan the options ask for: on the URDF arm, or on the seed's (joint or tip goal)."""
    if args.urdf:
        arm = _load_arm(args, allow_underactuated=True)
        if args.goal is None and args.goal_xy is None:
            raise ConfigurationError("--urdf needs --goal Q [Q ...] or --goal-xy X Y")
        return make_arm_ptp_plan(arm, _start(args, arm), args.goal, goal_xy=args.goal_xy, variant=variant,
                                 drive=args.drive, planner=args.planner)
    if args.planner == "optimal":
        raise ConfigurationError("--planner optimal needs a URDF arm (--urdf): the seed's arm is horizontal, its three "
                                 "periods serve")
    if args.drive:
        raise ConfigurationError("--drive goes with --urdf")
    if args.goal is not None and len(args.goal) != 2:
        raise ConfigurationError(f"--goal needs PHI PSI for the seed's arm, got {len(args.goal)} values")
    return make_ptp_plan(args.goal, goal_xy=args.goal_xy, elbow=args.elbow, variant=variant)


@command("move", "move r coordinates of your URDF arm along a quintic, passive joints free",
         Arg("--controlled", nargs="+", required=True,
             help="r coordinates: x, y, z (tip position), rx, ry, rz (tip orientation) or q:<joint>"),
         Arg("--to", nargs="+", type=_finite, default=None, help="goals of the controlled coordinates in their order "
             "[m or rad]; rotations rx/ry/rz take --to-rpy or --to-quat instead, except one alone (a planar arm's rz: "
             "its angle)"),
         OneOf(Arg("--to-rpy", nargs=3, type=_finite, metavar=("ROLL", "PITCH", "YAW"),
                   help="goal orientation of the tip for rx/ry/rz, URDF roll-pitch-yaw about the base axes [rad] "
                        "(default: the start orientation, e.g. to keep a tool axis)"),
               Arg("--to-quat", nargs=4, type=_finite, metavar=("W", "X", "Y", "Z"),
                   help="goal orientation as a quaternion, scalar first")),
         START, Arg("--duration", type=_positive, default=1.0, help="length of the move [s] (default 1)"),
         Arg("--hold", type=_nonnegative, default=0.5, help="time held at the goal afterwards [s]"),
         Arg("--lam", type=_positive, default=8.0, help="triple pole [1/s] (default 8)"), GUARD, PAYLOAD,
         SENSING("encoders (the seed's resolutions), velocity by differences, torque noise, passive friction"), SEED,
         ENGINE, FAULT, OUT("results/move"), arm="required")
def _move(args) -> int:
    out, arm = _out_dir(args.out), _load_arm(args)
    q0, variant = _start(args, arm), _variant(args)
    orientation = None
    if args.to_rpy is not None:
        orientation = rotation_from_rpy(*args.to_rpy, name="--to-rpy")
    elif args.to_quat is not None:
        orientation = rotation_from_quaternion(*args.to_quat, name="--to-quat")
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
         Arg("--joints", nargs=2, metavar=("A", "B"),
             help="the two joints swept (over their position limits; +-pi around --base without limits)"),
         Arg("--base", nargs="+", type=_finite,
             help="posture of the other joints [rad] (default zero where the limits allow, else mid-range)"),
         arm="optional")
def _singularity_map(args) -> int:
    from ..viz import joint_singularity_figure, save, singularity_figure  # matplotlib: imported when run

    out = _out_dir(args.out)
    if not args.urdf:
        smap = singularity_map(TwoLinkArm(payload=args.payload), resolution=args.resolution or 501, elbow=args.elbow)
        _lines(f"  {key}: {value:.4g}" for key, value in smap.complementarity().items())
        _wrote([save(singularity_figure(smap, start=START_XY), out / "singularity_map.png")])
        return 0
    if not (args.controlled and args.joints):
        raise ConfigurationError("--urdf needs --passive, --tip, --controlled and --joints")
    arm = _load_arm(args)
    jmap = joint_singularity_map(arm.with_payload(args.payload) if args.payload else arm, args.controlled,
                                 args.joints, base=args.base, resolution=args.resolution or 121)
    print(f"  {jmap.summary()}")
    _wrote([save(joint_singularity_figure(jmap), out / "singularity_map.png")])
    return 0
