"""An independent URDF kinematic chain for the tests: xml.etree + numpy, no pinocchio.

It reads the ``<joint>`` elements (origin xyz/rpy, axis, type) and composes the chain from the
root link to any link by hand: ``T_child = T_parent @ T_origin @ T_motion(q)``, with URDF's
fixed-axis roll-pitch-yaw ``Rz(yaw) Ry(pitch) Rx(roll)`` and Rodrigues' formula for the motion
of a revolute joint. The tests compare pinocchio's forward kinematics against it.
"""

from __future__ import annotations

import glob
import site
import sysconfig
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np


def _floats(text: str | None, default: tuple[float, ...]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    return np.array([float(x) for x in text.split()], dtype=float)


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit vector ``axis``: I + sin K + (1 - cos) K^2."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def homogeneous(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4) parent link -> joint frame
    axis: np.ndarray  # (3,) unit axis in the joint frame
    lower: float
    upper: float
    velocity: float


class UrdfChain:
    """The joints of a URDF, indexed by their child link."""

    def __init__(self, path: str | Path) -> None:
        root = ET.parse(str(path)).getroot()
        self.by_child: dict[str, UrdfJoint] = {}
        self.masses: dict[str, float] = {}
        for link in root.findall("link"):
            mass = link.find("inertial/mass")
            self.masses[link.get("name")] = 0.0 if mass is None else float(mass.get("value"))
        for j in root.findall("joint"):  # top-level only (not <transmission><joint>)
            origin = j.find("origin")
            xyz = _floats(None if origin is None else origin.get("xyz"), (0.0, 0.0, 0.0))
            rpy = _floats(None if origin is None else origin.get("rpy"), (0.0, 0.0, 0.0))
            R = rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])
            ax = j.find("axis")
            axis = _floats(None if ax is None else ax.get("xyz"), (1.0, 0.0, 0.0))
            lim = j.find("limit")

            def _lim(key: str, default: float, lim=lim) -> float:
                return default if lim is None or lim.get(key) is None else float(lim.get(key))

            joint = UrdfJoint(
                name=j.get("name"),
                type=j.get("type"),
                parent=j.find("parent").get("link"),
                child=j.find("child").get("link"),
                origin=homogeneous(R, xyz),
                axis=axis / np.linalg.norm(axis),
                lower=_lim("lower", -np.inf),
                upper=_lim("upper", np.inf),
                velocity=_lim("velocity", 0.0),
            )
            self.by_child[joint.child] = joint

    def chain(self, link: str) -> list[UrdfJoint]:
        """Joints from the root link down to ``link``, in order."""
        out = []
        while link in self.by_child:
            j = self.by_child[link]
            out.append(j)
            link = j.parent
        return out[::-1]

    def actuated(self, link: str) -> list[UrdfJoint]:
        return [j for j in self.chain(link) if j.type in ("revolute", "prismatic", "continuous")]

    def _walk(self, q: np.ndarray, link: str):
        """Yield (joint, joint frame in base, transform after the joint's motion)."""
        q = np.asarray(q, dtype=float)
        T = np.eye(4)
        i = 0
        for j in self.chain(link):
            frame = T @ j.origin
            if j.type in ("revolute", "continuous"):
                motion = homogeneous(rodrigues(j.axis, q[i]), np.zeros(3))
                i += 1
            elif j.type == "prismatic":
                motion = homogeneous(np.eye(3), j.axis * q[i])
                i += 1
            else:
                motion = np.eye(4)
            T = frame @ motion
            yield j, frame, T

    def fk(self, q: np.ndarray, link: str) -> np.ndarray:
        """(4, 4) pose of ``link`` in the root frame for actuated joint positions ``q``."""
        T = np.eye(4)
        for _, _, after in self._walk(q, link):
            T = after
        return T

    def axes(self, q: np.ndarray, link: str) -> tuple[np.ndarray, np.ndarray]:
        """Unit directions (n, 3) and points (n, 3) of the actuated joint axes, base frame."""
        dirs, points = [], []
        for j, frame, _ in self._walk(q, link):
            if j.type in ("revolute", "prismatic", "continuous"):
                dirs.append(frame[:3, :3] @ j.axis)
                points.append(frame[:3, 3])
        return np.array(dirs), np.array(points)


def line_distance(p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray) -> float:
    """Shortest distance between the lines ``p1 + t d1`` and ``p2 + t d2``."""
    n = np.cross(d1, d2)
    norm = np.linalg.norm(n)
    if norm < 1e-12:  # parallel lines: distance of p2 from line 1
        u = d1 / np.linalg.norm(d1)
        r = p2 - p1
        return float(np.linalg.norm(r - (r @ u) * u))
    return float(abs((p2 - p1) @ n) / norm)


def example_robot_data_dir() -> Path | None:
    """``share/example-robot-data/robots`` of the installed example-robot-data, or None."""
    roots = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    try:
        roots.update(site.getsitepackages())
    except AttributeError:  # pragma: no cover - virtualenvs without site.getsitepackages
        pass
    for root in sorted(roots):
        pattern = Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        hits = glob.glob(str(pattern))
        if hits:
            return Path(hits[0])
    return None
