"""The tool axis kept vertical while the tip moves: the stock UR5 with a passive wrist joint.

The UR5 of example-robot-data, wrist_3 passive (a brake and an encoder, no motor): its five
motors control the tip position x, y, z and the orientation components rx, ry, which keeps the
tool axis pointing down; the rotation about that axis (rz) is free, and so is wrist_3. The tip
moves 10 cm along y in 1 s. Runs on the native engine and on MuJoCo, prints the tool axis's
largest tilt after settling, and writes ``docs/ur5_tool_axis.png`` (or into the folder given).

Run: ``.venv/bin/python examples/tool_axis.py [OUT]``
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

import passivearm as pa
from passivearm.experiments import move_scenario

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from example_robots import urdf  # noqa: E402

START = np.array([0.0, -1.2, 1.2, -np.pi / 2, -np.pi / 2, 0.0])  # tool axis (0, 0, -1)
CONTROLLED = ("x", "y", "z", "rx", "ry")
MOVE, DURATION, HOLD = (0.0, 0.1, 0.0), 1.0, 1.0
#: The tool axis is judged after the move has settled, from this time on [s].
SETTLED = 1.5


def tilt(arm, q) -> np.ndarray:
    """Angle between the tool axis (tool0's z) and the downward vertical [rad], per sample."""
    axis = np.array([arm.tip_rotation(row)[:, 2] for row in q])
    return np.arctan2(np.hypot(axis[:, 0], axis[:, 1]), -axis[:, 2])  # accurate at small angles, unlike arccos


def run(engine: str):
    """The tool-axis task on one engine: (arm, MoveRun)."""
    arm = pa.load_urdf(urdf("ur5"), passive=["wrist_3_joint"], tip="tool0")
    goal = arm.tip_position(START) + np.array(MOVE)
    return arm, move_scenario(arm, CONTROLLED, goal, start=START, duration=DURATION, hold=HOLD, engine=engine)


def main(out: pathlib.Path) -> dict:
    import matplotlib.pyplot as plt

    from passivearm.viz import save

    fig, axes = plt.subplots(3, 1, figsize=(7.2, 7.6), sharex=True, constrained_layout=True)
    summary = {}
    for engine, style in (("native", "-"), ("mujoco", "--")):
        arm, move = run(engine)
        result = move.result
        angle = tilt(arm, result.q)
        settled = result.t >= SETTLED
        summary[engine] = {"max_tilt_settled": float(angle[settled].max()), "max_tilt": float(angle.max()),
                           "passive_travel": float(np.ptp(result.q[:, 5])), "stopped": result.stopped,
                           "tip_error": max(move.final_errors(arm)[name] for name in ("x", "y", "z"))}
        for name, colour in zip(("x", "y", "z"), ("tab:blue", "tab:orange", "tab:green")):
            axes[0].plot(result.t, result.coordinate(name), style, color=colour, lw=1.4, label=f"tip {name} ({engine})")
        axes[1].semilogy(result.t, np.maximum(angle, 1e-16), style, lw=1.4, label=f"tool-axis tilt ({engine})")
        axes[2].plot(result.t, result.q[:, 5], style, lw=1.4, label=f"wrist_3_joint, passive ({engine})")
        print(f"{engine}: tool axis tilt at most {summary[engine]['max_tilt']:.2e} rad during the move, "
              f"{summary[engine]['max_tilt_settled']:.2e} rad after {SETTLED} s; passive wrist_3 turned "
              f"{summary[engine]['passive_travel']:.3f} rad; tip error {summary[engine]['tip_error']:.1e} m")
    axes[0].set_ylabel("tip position [m]")
    axes[0].set_title("UR5, wrist_3 passive: tip +10 cm in y, tool axis held vertical\n"
                      "(x, y, z, rx, ry controlled; native solid, MuJoCo dashed)", fontsize=10)
    axes[0].legend(fontsize=7, ncol=2, loc="center right")
    axes[1].axhline(1e-3, color="tab:red", ls=":", lw=1.2, label="1 mrad")
    axes[1].set_ylabel("tilt of the tool axis [rad]")
    axes[1].legend(fontsize=7, loc="center right")
    axes[2].set_ylabel("passive joint [rad]")
    axes[2].set_xlabel("time t [s]")
    axes[2].legend(fontsize=7, loc="lower right")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    out.mkdir(parents=True, exist_ok=True)
    save(fig, out / "ur5_tool_axis.png")
    print(f"wrote {out / 'ur5_tool_axis.png'}")
    return summary


if __name__ == "__main__":
    import matplotlib

    matplotlib.use("Agg")
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parents[1] / "docs")
