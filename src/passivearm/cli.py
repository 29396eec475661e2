"""The ``passivearm`` command: a thin shell over the library."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .coupling import coupling_torque, dynamic_singularity
from .errors import PassiveArmError
from .models.two_link import TwoLinkArm
from .plan.ik import ELBOWS, inverse_kinematics

#: The seed's start posture for all Cartesian experiments (section 5.2) [m].
START_XY = (0.4, 0.0)


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line and exits with status 2."""

    def error(self, message):
        raise _UsageError(f"{self.prog}: {message}")


class _UsageError(Exception):
    pass


def _coupling(args) -> int:
    arm = TwoLinkArm(payload=args.payload)
    q = inverse_kinematics(arm, (args.x, args.y), elbow=args.elbow)
    qd = np.zeros(2)
    print(f"seed arm (Table 1), payload {arm.payload:g} kg, at x = {args.x:g} m, y = {args.y:g} m, at rest")
    print(f"elbow {args.elbow}: phi = {q[0]:+.6f} rad, psi = {q[1]:+.6f} rad")
    print(f"{'controlled':>10}  {'tau for 1 m/s^2 [N m]':>22}  {'singularity measure':>20}")
    for name in ("y", "x"):
        s = dynamic_singularity(arm, q, controlled=(name,))
        tau = coupling_torque(arm, q, qd, [args.acc], controlled=(name,))[0]
        print(f"{name:>10}  {tau * 1.0 / args.acc if args.acc else tau:>22.6f}  {s:>20.6f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="passivearm", description="Control of manipulators with passive joints (Arai & Tachi).")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = commands.add_parser("coupling", help="coupling torque and singularity measure of the seed's arm at one posture")
    p.add_argument("--x", type=float, default=START_XY[0], help="tip x [m] (default 0.4)")
    p.add_argument("--y", type=float, default=START_XY[1], help="tip y [m] (default 0)")
    p.add_argument("--elbow", choices=ELBOWS, default="down", help="elbow posture (default down: psi > 0)")
    p.add_argument("--payload", type=float, default=0.0, help="tip payload [kg]")
    p.add_argument("--acc", type=float, default=1.0, help="desired acceleration of the controlled coordinate [m/s^2]")
    p.set_defaults(run=_coupling)
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit status (2 for bad input, one line on stderr)."""
    try:
        args = build_parser().parse_args(argv)
        return args.run(args)
    except _UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except (PassiveArmError, OSError) as exc:
        print(f"passivearm: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
