"""Write ``painter6.urdf`` and ``painter6_rail.urdf``, the built-ins (kinematics/robots/).

painter6 is sprayplan's own model of a 6-axis painting robot of the GR680 class (whose
kinematic data are not public): a turret, a 0.95 m upper arm, a 1.1 m forearm and an oblique
("bent") wrist whose three axes do not meet in one point. Run this script after changing a
number below; the URDF it writes is what the package ships.

Wrist: axis 4 rolls about the forearm (x); axis 5 is tilted 60 deg from axis 4 and offset
60 mm from it; axis 6 is tilted 60 deg back from axis 5 and offset 50 mm from it. At q5 = 0
the wrist is bent by 120 deg; axes 4 and 6 become parallel (the wrist singularity) at
q5 = +-180 deg, outside the joint range. The spray gun is mounted at 60 deg to the flange
axis, its tip 0.25 m beyond the flange.

Inertial parameters are ESTIMATES from solid boxes and cylinders of the link envelopes
(arm mass 458 kg), not data from any manufacturer.

Visuals: every moving link and the base carry a few ``<visual>`` boxes and cylinders (the gun is
drawn on link_6, which carries the flange) so that viewers such as
:mod:`sprayplan.analysis.view` show an arm; they are for display only and play no part in the
kinematics or dynamics. The same shapes, 10 mm larger on every side, are the links'
``<collision>`` shapes (:mod:`sprayplan.cell` checks them against the part, the cell and each
other). The frames ``tool0`` and ``gun_tip`` have no geometry.

painter6_rail: the same arm on a 3 m linear track along the base y axis (a 7th axis, as
paint lines use them): a fixed ``rail`` link and a prismatic ``joint_rail`` (+-1.5 m,
1.0 m/s) carrying ``base_link`` on a 150 kg carriage (an estimate, like the rest).
"""

from __future__ import annotations

import math
from pathlib import Path

ROBOTS = Path(__file__).resolve().parents[1] / "src" / "sprayplan" / "kinematics" / "robots"
OUT = ROBOTS / "painter6.urdf"
OUT_RAIL = ROBOTS / "painter6_rail.urdf"
RAIL = (-1.5, 1.5, 1.0, 5000.0)  # lower m, upper m, velocity m/s, effort N

T4 = math.radians(60.0)  # tilt of axis 5 from axis 4
D5 = (math.cos(T4), 0.0, math.sin(T4))  # axis 5 (joint frames stay parallel to the base)
# axis 6: axis 4 turned 180 deg about axis 5 -> 60 deg from axis 5, 120 deg from axis 4
D6 = (2 * D5[0] * D5[0] - 1.0, 0.0, 2 * D5[0] * D5[2])

# (name, parent xyz, axis, lower deg, upper deg, velocity deg/s, effort N m)
JOINTS = [
    ("joint_1", (0.0, 0.0, 0.50), (0, 0, 1), -170, 170, 130, 6000),
    ("joint_2", (0.20, 0.0, 0.35), (0, 1, 0), -90, 110, 120, 9000),
    ("joint_3", (0.0, 0.0, 0.95), (0, 1, 0), -80, 170, 140, 5000),
    ("joint_4", (0.30, 0.0, 0.15), (1, 0, 0), -270, 270, 400, 800),
    ("joint_5", (0.80, 0.06, 0.0), D5, -240, 240, 450, 600),
    ("joint_6", (0.12 * D5[0], -0.05, 0.12 * D5[2]), D6, -360, 360, 500, 400),
]

# link inertial estimates: (mass kg, centre of mass xyz, box size xyz) in the link frame
LINKS = [
    ("link_1", 170.0, (0.05, 0.0, 0.20), (0.60, 0.55, 0.45)),
    ("link_2", 130.0, (0.0, 0.0, 0.47), (0.28, 0.32, 1.10)),
    ("link_3", 90.0, (0.12, 0.0, 0.10), (0.50, 0.30, 0.35)),
    ("link_4", 50.0, (0.40, 0.0, 0.0), (0.85, 0.20, 0.20)),
    ("link_5", 12.0, (0.06, 0.0, 0.06), (0.18, 0.15, 0.15)),
    ("link_6", 6.0, (0.5 * 0.10 * D6[0], 0.0, 0.5 * 0.10 * D6[2]), (0.12, 0.12, 0.12)),
]

FLANGE_OFFSET = 0.10  # m from the axis-6 origin along axis 6
GUN_TILT = math.radians(60.0)  # gun axis from flange axis
GUN_LENGTH = 0.25  # m from flange to gun tip

# display colours (rgba): name -> colour; materials are declared once at the top of the URDF
MATERIALS = {
    "painter6_white": (0.92, 0.92, 0.89, 1.0),
    "painter6_orange": (0.93, 0.45, 0.12, 1.0),
    "painter6_dark": (0.22, 0.23, 0.26, 1.0),
    "painter6_gun": (0.62, 0.64, 0.68, 1.0),
}

_Y = (math.pi / 2, 0.0, 0.0)  # rpy that turns a cylinder's z axis onto the link's y axis
_X = (0.0, math.pi / 2, 0.0)  # ... onto the link's x axis


def _pitch(d: tuple[float, float, float]) -> tuple[float, float, float]:
    """Roll-pitch-yaw that turns a cylinder's z axis onto the direction ``d`` (x-z plane)."""
    return (0.0, math.atan2(d[0], d[2]), 0.0)


def _visuals() -> dict[str, list[tuple]]:
    """Display shapes per link: (shape, size, xyz, rpy, material) in the link frame.

    ``shape`` is ``"box"`` (size = x, y, z extents [m]) or ``"cylinder"`` (size = radius,
    length [m]; the cylinder's axis is its local z, turned by ``rpy``). Link frames are
    parallel to the base at q = 0, so the shapes follow the joint origins of :data:`JOINTS`.
    """
    d5 = D5
    j6 = JOINTS[5][1]
    flange = (FLANGE_OFFSET * D6[0], 0.0, FLANGE_OFFSET * D6[2])
    g_pitch = math.atan2(D6[0], D6[2]) + GUN_TILT  # the gun axis in link_6's x-z plane
    g = (math.sin(g_pitch), 0.0, math.cos(g_pitch))

    def along(p0: tuple[float, ...], d: tuple[float, ...], s: float) -> tuple[float, ...]:
        return tuple(a + s * b for a, b in zip(p0, d, strict=True))

    body, nozzle = 0.19, 0.06  # gun body and nozzle lengths [m]; they end at the gun tip
    return {
        "base_link": [
            ("box", (0.80, 0.80, 0.06), (0.0, 0.0, 0.03), (0, 0, 0), "painter6_dark"),
            ("cylinder", (0.22, 0.44), (0.0, 0.0, 0.28), (0, 0, 0), "painter6_white"),
        ],
        "link_1": [
            ("cylinder", (0.30, 0.12), (0.0, 0.0, 0.06), (0, 0, 0), "painter6_orange"),
            ("box", (0.42, 0.34, 0.30), (0.10, 0.0, 0.27), (0, 0, 0), "painter6_white"),
            ("cylinder", (0.15, 0.42), JOINTS[1][1], _Y, "painter6_orange"),
        ],
        "link_2": [
            ("box", (0.20, 0.24, 0.95), (0.0, 0.0, 0.475), (0, 0, 0), "painter6_white"),
            ("cylinder", (0.13, 0.36), JOINTS[2][1], _Y, "painter6_orange"),
        ],
        "link_3": [
            ("box", (0.36, 0.28, 0.30), (0.07, 0.0, 0.10), (0, 0, 0), "painter6_white"),
            ("cylinder", (0.12, 0.10), (0.27, 0.0, 0.15), _X, "painter6_dark"),
        ],
        "link_4": [
            ("cylinder", (0.09, 0.70), (0.37, 0.0, 0.0), _X, "painter6_white"),
            ("box", (0.12, 0.18, 0.15), (0.75, 0.03, 0.0), (0, 0, 0), "painter6_orange"),
        ],
        "link_5": [
            (
                "cylinder",
                (0.07, 0.16),
                along((0.0, j6[1] / 2, 0.0), d5, 0.06),
                _pitch(d5),
                "painter6_orange",
            ),
        ],
        "link_6": [
            (
                "cylinder",
                (0.055, FLANGE_OFFSET),
                along((0, 0, 0), D6, FLANGE_OFFSET / 2),
                _pitch(D6),
                "painter6_dark",
            ),
            ("box", (0.09, 0.09, 0.05), flange, _pitch(D6), "painter6_dark"),
            ("cylinder", (0.035, body), along(flange, g, body / 2), _pitch(g), "painter6_gun"),
            (
                "cylinder",
                (0.012, nozzle),
                along(flange, g, GUN_LENGTH - nozzle / 2),
                _pitch(g),
                "painter6_dark",
            ),
        ],
    }


#: How much larger the ``<collision>`` shapes are than the visuals, on every side [m].
COLLISION_MARGIN = 0.01


def _visual_lines(link: str) -> list[str]:
    """The link's ``<visual>`` shapes, then the same grown by the margin as ``<collision>``."""
    out, collisions = [], []
    m = COLLISION_MARGIN
    for shape, size, xyz, rpy, material in _visuals()[link]:
        if shape == "box":
            geometry = f'<box size="{_f(size)}"/>'
            grown = f'<box size="{_f(tuple(s + 2 * m for s in size))}"/>'
        else:
            geometry = f'<cylinder radius="{size[0]:.6g}" length="{size[1]:.6g}"/>'
            grown = f'<cylinder radius="{size[0] + m:.6g}" length="{size[1] + 2 * m:.6g}"/>'
        origin = f'<origin xyz="{_f(xyz)}" rpy="{" ".join(f"{a:.7g}" for a in rpy)}"/>'
        out.append(
            f"    <visual>{origin}"
            f'<geometry>{geometry}</geometry><material name="{material}"/></visual>'
        )
        collisions.append(f"    <collision>{origin}<geometry>{grown}</geometry></collision>")
    return out + collisions


def _box_inertia(m: float, size: tuple[float, float, float]) -> tuple[float, float, float]:
    a, b, c = size
    return (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)


def _f(v: tuple[float, ...]) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def _urdf(rail: bool) -> str:
    """The URDF text of painter6, on its rail if ``rail``."""
    flange_pitch = math.atan2(D6[0], D6[2])  # flange z along axis 6
    name = "painter6_rail" if rail else "painter6"
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    lines.append("  <!-- generated by tools/gen_painter6.py; inertias are estimates -->")
    for name, rgba in MATERIALS.items():
        lines.append(f'  <material name="{name}"><color rgba="{_f(rgba)}"/></material>')
    if rail:
        lo, hi, vel, eff = RAIL
        lines += [
            '  <link name="rail">',
            '    <visual><origin xyz="0 0 -0.05"/><geometry><box size="0.5 3.6 0.1"/></geometry>'
            '<material name="painter6_dark"/></visual>',
            "  </link>",
            '  <joint name="joint_rail" type="prismatic">',
            '    <parent link="rail"/><child link="base_link"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>',
            f'    <limit lower="{lo:g}" upper="{hi:g}" velocity="{vel:g}" effort="{eff:g}"/>',
            "  </joint>",
        ]
    lines.append('  <link name="base_link">')
    mass = 400 if rail else 250  # the carriage adds 150 kg
    lines.append(f'    <inertial><mass value="{mass}"/><origin xyz="0 0 0.25"/>')
    lines.append('      <inertia ixx="20" ixy="0" ixz="0" iyy="20" iyz="0" izz="15"/></inertial>')
    lines += _visual_lines("base_link")
    lines.append("  </link>")
    parent = "base_link"
    for (jname, xyz, axis, lo, hi, vel, eff), (lname, m, com, size) in zip(
        JOINTS, LINKS, strict=True
    ):
        ixx, iyy, izz = _box_inertia(m, size)
        lines += [
            f'  <link name="{lname}">',
            f'    <inertial><mass value="{m:g}"/><origin xyz="{_f(com)}"/>',
            f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" '
            f'izz="{izz:.6g}"/></inertial>',
            *_visual_lines(lname),
            "  </link>",
            f'  <joint name="{jname}" type="revolute">',
            f'    <parent link="{parent}"/><child link="{lname}"/>',
            f'    <origin xyz="{_f(xyz)}" rpy="0 0 0"/><axis xyz="{_f(axis)}"/>',
            f'    <limit lower="{math.radians(lo):.6f}" upper="{math.radians(hi):.6f}" '
            f'velocity="{math.radians(vel):.6f}" effort="{eff}"/>',
            "  </joint>",
        ]
        parent = lname
    fx = (FLANGE_OFFSET * D6[0], 0.0, FLANGE_OFFSET * D6[2])
    lines += [
        '  <link name="tool0"/>',
        '  <joint name="flange" type="fixed">',
        '    <parent link="link_6"/><child link="tool0"/>',
        f'    <origin xyz="{_f(fx)}" rpy="0 {flange_pitch:.6f} 0"/>',
        "  </joint>",
        '  <link name="gun_tip"/>',
        '  <joint name="gun" type="fixed">',
        '    <parent link="tool0"/><child link="gun_tip"/>',
        f'    <origin xyz="{GUN_LENGTH * math.sin(GUN_TILT):.6f} 0 '
        f'{GUN_LENGTH * math.cos(GUN_TILT):.6f}" rpy="0 {GUN_TILT:.6f} 0"/>',
        "  </joint>",
        "</robot>",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    """Write both URDFs."""
    for path, rail in ((OUT, False), (OUT_RAIL, True)):
        path.write_text(_urdf(rail))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
