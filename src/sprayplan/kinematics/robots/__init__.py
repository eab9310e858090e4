"""Built-in robot descriptions, loaded by name.

Each built-in is a URDF shipped inside the package plus the defaults a scenario needs (the TCP
frame and a home configuration). :meth:`sprayplan.kinematics.robot.Robot.builtin` loads one;
:func:`urdf_text` gives the URDF for use elsewhere. This module knows only files and names: it
imports nothing from the rest of the package but its errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ...errors import RobotError

__all__ = ["BuiltinRobot", "BUILTINS", "builtin_entry", "builtin_names", "urdf_path", "urdf_text"]


@dataclass(frozen=True)
class BuiltinRobot:
    """Metadata of a built-in robot.

    Attributes:
        urdf: file name inside this package.
        tcp_frame: default TCP frame (the gun tip).
        home: default configuration, the IK seed when a scenario gives none, in SI units
            per joint type: [rad] for revolute joints, [m] for prismatic ones.
        description: one line for ``sprayplan robots``.
    """

    urdf: str
    tcp_frame: str
    home: tuple[float, ...]
    description: str


BUILTINS: dict[str, BuiltinRobot] = {
    "painter6": BuiltinRobot(
        urdf="painter6.urdf",
        tcp_frame="gun_tip",
        home=tuple(math.radians(x) for x in (0.0, 10.0, 10.0, 0.0, 60.0, 0.0)),
        description=(
            "6-axis painting robot of the GR680 class, reach 2.7 m, oblique non-spherical "
            "wrist (60 deg tilts, 60/50 mm offsets), gun tip 0.25 m beyond the flange; "
            "inertias are estimates"
        ),
    ),
    "painter6_rail": BuiltinRobot(
        urdf="painter6_rail.urdf",
        tcp_frame="gun_tip",
        home=(0.0, *(math.radians(x) for x in (0.0, 10.0, 10.0, 0.0, 60.0, 0.0))),
        description=(
            "painter6 on a 3 m linear track along its base y axis (7 axes: joint_rail, "
            "prismatic +-1.5 m at 1 m/s, then painter6's six); inertias are estimates"
        ),
    ),
}


def builtin_names() -> list[str]:
    """Names of the built-in robots, sorted."""
    return sorted(BUILTINS)


def builtin_entry(name: str) -> BuiltinRobot:
    """The metadata of built-in robot ``name``; a :class:`RobotError` listing them if unknown."""
    try:
        return BUILTINS[name]
    except KeyError:
        raise RobotError(
            f"unknown robot '{name}'; built-in robots: {', '.join(builtin_names())} "
            "(or give a URDF path)"
        ) from None


def urdf_path(name: str) -> Path:
    """Path of a built-in robot's URDF file."""
    entry = builtin_entry(name)
    return Path(str(resources.files(__package__).joinpath(entry.urdf)))


def urdf_text(name: str) -> str:
    """The URDF of a built-in robot, as text."""
    return urdf_path(name).read_text()
