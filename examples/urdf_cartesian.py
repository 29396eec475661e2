"""A URDF arm controlled in Cartesian coordinates with a passive joint (run from the repository root).

The 3R arm of ``planar3.urdf`` is laid flat (gravity along the joint axes), its elbow passive; the
two motors drive the tip's x and z along a quintic while the elbow follows through dynamic
coupling. Then the same move is simulated in MuJoCo, and the two engines are compared.

    .venv/bin/python examples/urdf_cartesian.py [OUTPUT.png]
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

import passivearm as pa
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.plan import Quintic
from passivearm.sim import Phase, make_plant, simulate
from passivearm.viz import plot_response, save

HERE = pathlib.Path(__file__).resolve().parent


def main(out: str = "results/urdf_cartesian.png") -> dict:
    arm = pa.load_urdf(HERE / "planar3.urdf", passive=["elbow"], tip="tool", gravity=(0.0, -9.81, 0.0),
                       friction={"shoulder": 0.5, "wrist": 0.1}, armature={"shoulder": 0.05, "wrist": 0.01})
    q0 = np.array([0.3, 0.9, -0.6])
    start = pa.coordinates(arm, ("x", "z")).value(arm, q0)
    goal = start + np.array([0.03, 0.03])
    controller = OperationalController(arm, ("x", "z"), Quintic(start, goal, 0.8), triple_pole_gains(8.0),
                                       tol=1e-3)
    phases = [Phase(1.5, controller, (False,), "x, z controlled; elbow free")]
    native = simulate(make_plant(arm), phases, q0)
    mujoco = simulate(make_plant(arm, engine="mujoco"), phases, q0)
    error = float(np.max(np.abs(np.array([native.coordinates["x"][-1], native.coordinates["z"][-1]]) - goal)))
    engines = float(np.max(np.abs(native.q - mujoco.q)))
    fig_ax = plot_response(native, ["x", "z"])
    fig_ax.set_title("planar 3R arm from URDF, passive elbow: tip x and z controlled")
    save(fig_ax.figure, out)
    print(f"tip error at the end {error:.2e} m; native vs MuJoCo max joint difference {engines:.2e} rad; "
          f"min |singularity measure| {np.nanmin(np.abs(native.singularity)):.3f}; wrote {out}")
    return {"error": error, "engines": engines, "stopped": native.stopped}


if __name__ == "__main__":
    main(*sys.argv[1:])
