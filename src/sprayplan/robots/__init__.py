"""Built-in robot descriptions, loaded by name.

Each built-in is a URDF shipped inside the package plus the defaults a scenario needs
(the TCP frame and a home configuration). :func:`load_builtin` returns a ready
:class:`~sprayplan.robot.Robot`; :func:`urdf_text` gives the URDF for use elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["BuiltinRobot", "BUILTINS", "builtin_names", "load_builtin", "urdf_path", "urdf_text"]


@dataclass(frozen=True)
class BuiltinRobot:
    """Metadata of a built-in robot.

    Attributes:
        urdf: file name inside this package.
        tcp_frame: default TCP frame (the gun tip).
        home_deg: default configuration [deg], the IK seed when a scenario gives none.
        description: one line for ``sprayplan robots``.
    """

    urdf: str
    tcp_frame: str
    home_deg: tuple[float, ...]
    description: str


BUILTINS: dict[str, BuiltinRobot] = {
    "painter6": BuiltinRobot(
        urdf="painter6.urdf",
        tcp_frame="gun_tip",
        home_deg=(0.0, 10.0, 10.0, 0.0, 60.0, 0.0),
        description=(
            "6-axis painting robot of the GR680 class, reach 2.7 m, oblique non-spherical "
            "wrist (60 deg tilts, 60/50 mm offsets), gun tip 0.25 m beyond the flange; "
            "inertias are estimates"
        ),
    ),
}


def builtin_names() -> list[str]:
    """Names of the built-in robots, sorted."""
    return sorted(BUILTINS)


def _entry(name: str) -> BuiltinRobot:
    from ..errors import RobotError

    try:
        return BUILTINS[name]
    except KeyError:
        raise RobotError(
            f"unknown robot '{name}'; built-in robots: {', '.join(builtin_names())} "
            "(or give a URDF path)"
        ) from None


def urdf_path(name: str) -> Path:
    """Path of a built-in robot's URDF file."""
    entry = _entry(name)
    return Path(str(resources.files(__package__).joinpath(entry.urdf)))


def urdf_text(name: str) -> str:
    """The URDF of a built-in robot, as text."""
    return urdf_path(name).read_text()


def load_builtin(name: str, tcp_frame: str | None = None, tool=None):
    """Load a built-in robot as a :class:`~sprayplan.robot.Robot`.

    Args:
        name: a name from :func:`builtin_names`.
        tcp_frame: frame the tool is attached to; the built-in's gun tip if ``None``.
        tool: optional :class:`pinocchio.SE3` from ``tcp_frame`` to the tool tip.
    """
    from ..robot import Robot

    entry = _entry(name)
    return Robot.from_urdf(
        urdf_path(name),
        tcp_frame or entry.tcp_frame,
        tool,
        home=np.radians(entry.home_deg),
        name=name,
    )
