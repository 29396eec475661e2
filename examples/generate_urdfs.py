"""Write the example URDF arms of this folder (run: python examples/generate_urdfs.py).

Every link is a uniform cylinder along its x axis; joints are revolute. The files are committed,
so this script only documents how they were made.
"""

from __future__ import annotations

import pathlib

HERE = pathlib.Path(__file__).resolve().parent


def _link(name: str, length: float, mass: float, radius: float) -> str:
    iyy = mass * (3 * radius**2 + length**2) / 12
    # A thin rod (radius 0) keeps a tiny axial inertia: MuJoCo needs a positive definite inertia.
    ixx = mass * radius**2 / 2 if radius > 0 else iyy * 1e-6
    geometry = (
        f'<visual><origin xyz="{length / 2} 0 0" rpy="0 1.5707963267948966 0"/>'
        f'<geometry><cylinder radius="{max(radius, 0.01)}" length="{length}"/></geometry></visual>'
    )
    return (
        f'  <link name="{name}">\n'
        f'    <inertial><origin xyz="{length / 2} 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{iyy!r}"/></inertial>\n'
        f"    {geometry}\n  </link>\n"
    )


def chain(name: str, links, *, radius: float = 0.02, joint_type: str = "revolute") -> str:
    """A serial chain: ``links`` are (joint name, axis xyz, joint origin rpy, length, mass)."""
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="base"/>\n']
    parent, offset = "base", 0.0
    for index, (joint, axis, rpy, length, mass) in enumerate(links):
        child = f"link{index + 1}"
        parts.append(_link(child, length, mass, radius))
        limit = '<limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/>' if joint_type == "revolute" else ""
        parts.append(
            f'  <joint name="{joint}" type="{joint_type}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{offset} 0 0" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}</joint>\n'
        )
        parent, offset = child, length
    parts.append(f'  <link name="tool"/>\n  <joint name="tool_joint" type="fixed"><parent link="{parent}"/>'
                 f'<child link="tool"/><origin xyz="{offset} 0 0"/></joint>\n</robot>\n')
    return "".join(parts)


def main() -> None:
    files = {
        # The seed's arm (Table 1) as thin rods: equal to TwoLinkArm with JM and D1 given at load.
        "two_link.urdf": chain("seed_two_link", [("phi", "0 0 1", "0 0 0", 0.3, 2.0), ("psi", "0 0 1", "0 0 0", 0.3, 1.0)], radius=0.0),
        # A vertical planar 3R arm under gravity, middle joint passive (1 passive, 2 active).
        "planar3.urdf": chain("planar3", [
            ("shoulder", "0 1 0", "0 0 0", 0.35, 2.0), ("elbow", "0 1 0", "0 0 0", 0.3, 1.2), ("wrist", "0 1 0", "0 0 0", 0.15, 0.5),
        ]),
        # A 6R spatial arm (yaw, pitch, pitch, yaw, pitch, yaw), joints 3 and 5 passive.
        "spatial6.urdf": chain("spatial6", [
            ("j1", "0 0 1", "0 0 0", 0.1, 3.0), ("j2", "0 1 0", "0 0 0", 0.4, 2.5), ("j3", "0 1 0", "0 0 0", 0.35, 2.0),
            ("j4", "0 0 1", "0 0 0", 0.25, 1.0), ("j5", "0 1 0", "0 0 0", 0.15, 0.8), ("j6", "0 0 1", "0 0 0", 0.1, 0.3),
        ]),
        # A horizontal 3R arm with a single actuator (joint 1) and two passive joints: positioned
        # by releasing one brake at a time (seed, end of section 2.2).
        "underactuated3.urdf": chain("underactuated3", [
            ("a1", "0 0 1", "0 0 0", 0.3, 2.0), ("p2", "0 0 1", "0 0 0", 0.25, 1.0), ("p3", "0 0 1", "0 0 0", 0.2, 0.6),
        ], joint_type="continuous"),
    }
    for name, text in files.items():
        (HERE / name).write_text(text, encoding="utf-8")
        print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main()
