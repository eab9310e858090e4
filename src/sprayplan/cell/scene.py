"""The cell around the robot: obstacles, the floor, the clearance, and the part's bodies.

:class:`Cell` is what a job's ``cell:`` section describes (the parsing of YAML with line
numbers is the scenario layer's; :func:`cell_from_mapping` turns a plain mapping into a
:class:`Cell` and names the field of any error). :class:`Body` is one fixed collision body
(an obstacle, the floor or the part) as a coal geometry placed in the robot base frame.

Conventions: lengths in metres, angles in radians except ``rpy_deg`` in the YAML; every
pose is in the robot base frame.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import trimesh

from ..errors import ScenarioError

__all__ = [
    "DEFAULT_CLEARANCE",
    "Body",
    "BodyRole",
    "Cell",
    "Obstacle",
    "ObstacleKind",
    "cell_from_mapping",
    "mesh_body",
    "panel_body",
]

#: Least distance kept between any two checked bodies when a job gives none [m].
DEFAULT_CLEARANCE = 0.02

#: Half the side of the square slab standing for the floor [m], and its thickness [m].
_FLOOR_HALF_SIDE = 50.0
_FLOOR_THICKNESS = 0.1

_AXES = {"x": 0, "y": 1, "z": 2}


def _frozen(a: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    try:
        arr = np.array(a, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(name, a, f"must be {shape[0]} numbers") from None
    if arr.shape != shape:
        raise ScenarioError(name, a, f"must be {shape[0]} numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(name, a, "must be finite numbers")
    arr.setflags(write=False)
    return arr


def _positive(value: object, name: str, *, allow_zero: bool = False) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ScenarioError(name, value, "must be a number [m]") from None
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        what = "non-negative" if allow_zero else "positive"
        raise ScenarioError(name, value, f"must be a finite {what} length [m]")
    return x


class ObstacleKind(enum.Enum):
    """Shape of an :class:`Obstacle`."""

    BOX = "box"
    CYLINDER = "cylinder"
    MESH = "mesh"


class BodyRole(enum.Enum):
    """What a fixed collision body is; the gun may approach only a ``PART`` while spraying."""

    OBSTACLE = "obstacle"
    FLOOR = "floor"
    PART = "part"


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A fixed obstacle in the cell: a box, a cylinder or a mesh, in the robot base frame.

    Build one with :meth:`box`, :meth:`cylinder` or :meth:`mesh`.

    Attributes:
        name: label used in reports (unique within a :class:`Cell`).
        kind: the shape.
        center: (3,) centre of the box or cylinder, origin of the mesh [m].
        rotation: (3, 3) orientation of the shape in the base frame.
        size: (3,) full edge lengths of a box [m] (zeros for other kinds).
        radius: cylinder radius [m] (0 for other kinds).
        length: cylinder length along its axis [m] (0 for other kinds).
        mesh_path: mesh file (STL, OBJ, PLY; in metres) of a ``MESH`` obstacle, else ``None``.
        where: dotted name of the obstacle in the job, for messages (``cell.obstacles[2]``).
    """

    name: str
    kind: ObstacleKind
    center: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    size: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.0
    length: float = 0.0
    mesh_path: Path | None = None
    where: str = "cell.obstacles"

    def __post_init__(self) -> None:
        f = self.where
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError(f"{f}.name", self.name, "must be a non-empty string")
        if not isinstance(self.kind, ObstacleKind):
            raise ScenarioError(
                f, self.kind, f"kind must be one of {', '.join(k.value for k in ObstacleKind)}"
            )
        object.__setattr__(self, "center", _frozen(self.center, (3,), f"{f}.center"))
        rot = _frozen(self.rotation, (3, 3), f"{f}.rotation")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
            raise ScenarioError(f"{f}.rotation", self.rotation, "must be a rotation matrix")
        object.__setattr__(self, "rotation", rot)
        object.__setattr__(self, "size", _frozen(self.size, (3,), f"{f}.size"))
        if self.kind is ObstacleKind.BOX:
            for i, s in enumerate(self.size):
                _positive(s, f"{f}.size[{i}]")
        elif self.kind is ObstacleKind.CYLINDER:
            object.__setattr__(self, "radius", _positive(self.radius, f"{f}.radius"))
            object.__setattr__(self, "length", _positive(self.length, f"{f}.length"))
        else:
            if self.mesh_path is None:
                raise ScenarioError(f"{f}.mesh", None, "a mesh obstacle needs a mesh file")
            path = Path(self.mesh_path)
            if not path.is_file():
                raise ScenarioError(f"{f}.mesh", str(path), f"no such mesh file: {path}")
            object.__setattr__(self, "mesh_path", path)

    # ------------------------------------------------------------------ construction
    @classmethod
    def box(
        cls,
        name: str,
        center: Sequence[float],
        size: Sequence[float],
        *,
        rotation: np.ndarray | None = None,
        where: str = "cell.obstacles",
    ) -> Obstacle:
        """A box of full edge lengths ``size`` [m] centred at ``center`` [m]."""
        return cls(
            name,
            ObstacleKind.BOX,
            np.asarray(center, float),
            np.eye(3) if rotation is None else rotation,
            np.asarray(size, float),
            where=where,
        )

    @classmethod
    def cylinder(
        cls,
        name: str,
        center: Sequence[float],
        radius: float,
        length: float,
        axis: str | Sequence[float] = "z",
        *,
        where: str = "cell.obstacles",
    ) -> Obstacle:
        """A cylinder of ``radius`` and ``length`` [m] centred at ``center`` [m].

        ``axis`` is ``x``, ``y``, ``z`` or a 3-vector in the base frame.
        """
        return cls(
            name,
            ObstacleKind.CYLINDER,
            np.asarray(center, float),
            _axis_rotation(axis, f"{where}.axis"),
            radius=radius,
            length=length,
            where=where,
        )

    @classmethod
    def mesh(
        cls,
        name: str,
        path: str | Path,
        xyz: Sequence[float] = (0.0, 0.0, 0.0),
        rpy_deg: Sequence[float] = (0.0, 0.0, 0.0),
        *,
        where: str = "cell.obstacles",
    ) -> Obstacle:
        """A mesh file (in metres) placed at ``xyz`` [m] with roll-pitch-yaw ``rpy_deg`` [deg]."""
        rpy = _frozen(rpy_deg, (3,), f"{where}.rpy_deg")
        rot = pin.rpy.rpyToMatrix(*np.radians(rpy))
        return cls(
            name, ObstacleKind.MESH, np.asarray(xyz, float), rot, mesh_path=Path(path), where=where
        )

    def body(self) -> Body:
        """This obstacle as a collision :class:`Body`."""
        pose = pin.SE3(np.array(self.rotation), np.array(self.center))
        if self.kind is ObstacleKind.BOX:
            geom = coal.Box(*self.size)
            half = 0.5 * np.array(self.size)
            return Body(self.name, geom, pose, BodyRole.OBSTACLE, np.zeros(3), half)
        if self.kind is ObstacleKind.CYLINDER:
            geom = coal.Cylinder(self.radius, self.length)
            half = np.array([self.radius, self.radius, 0.5 * self.length])
            return Body(self.name, geom, pose, BodyRole.OBSTACLE, np.zeros(3), half)
        try:
            mesh = trimesh.load(self.mesh_path, force="mesh")
        except Exception as exc:  # trimesh raises many kinds
            raise ScenarioError(
                f"{self.where}.mesh", str(self.mesh_path), f"cannot read mesh: {exc}"
            ) from None
        return mesh_body(
            self.name,
            np.asarray(mesh.vertices),
            np.asarray(mesh.faces),
            pose=pose,
            role=BodyRole.OBSTACLE,
            field=f"{self.where}.mesh",
        )


def _axis_rotation(axis: str | Sequence[float], name: str) -> np.ndarray:
    """A rotation taking the z axis onto ``axis``."""
    if isinstance(axis, str):
        if axis not in _AXES:
            raise ScenarioError(name, axis, "must be x, y, z or a 3-vector")
        v = np.eye(3)[_AXES[axis]]
    else:
        v = _frozen(axis, (3,), name)
        if np.linalg.norm(v) < 1e-12:
            raise ScenarioError(name, axis, "must not be the zero vector")
        v = v / np.linalg.norm(v)
    q = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), v)
    return q.toRotationMatrix()


@dataclass(frozen=True, eq=False)
class Body:
    """One fixed collision body in the base frame.

    Attributes:
        name: label used in reports.
        geometry: the coal collision geometry, in the body frame.
        pose: placement of the body frame in the base frame.
        role: obstacle, floor or part.
        bound_center: (3,) centre of a box that holds the geometry, in the body frame [m].
        bound_half: (3,) half edges of that box [m] (the checker's quick lower bound).
    """

    name: str
    geometry: coal.CollisionGeometry
    pose: pin.SE3
    role: BodyRole
    bound_center: np.ndarray
    bound_half: np.ndarray


def mesh_body(
    name: str,
    vertices: np.ndarray,
    faces: np.ndarray,
    *,
    pose: pin.SE3 | None = None,
    role: BodyRole = BodyRole.PART,
    field: str = "part.mesh",
) -> Body:
    """A triangle mesh as a coal ``BVHModelOBBRSS`` (exact surface, no convex hull).

    Args:
        name: label used in reports.
        vertices: (n, 3) vertex positions in the body frame [m].
        faces: (m, 3) vertex indices of each triangle.
        pose: placement of the body frame in the base frame (identity if ``None``).
        role: :attr:`BodyRole.PART` for the part being painted.
        field: job field named by errors.
    """
    v = np.ascontiguousarray(vertices, dtype=float)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3 or f.ndim != 2 or f.shape[1] != 3 or not len(f):
        raise ScenarioError(field, name, "a mesh needs (n, 3) vertices and (m, 3) faces")
    if not np.all(np.isfinite(v)):
        raise ScenarioError(field, name, "mesh vertices must be finite")
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(f), len(v))
    bvh.addVertices(v)
    bvh.addTriangles(f)
    bvh.endModel()
    lo, hi = v.min(axis=0), v.max(axis=0)
    return Body(
        name,
        bvh,
        pose or pin.SE3.Identity(),
        role,
        0.5 * (lo + hi),
        np.maximum(0.5 * (hi - lo), 1e-9),
    )


def panel_body(
    center: Sequence[float],
    normal: Sequence[float],
    up: Sequence[float],
    width: float,
    height: float,
    thickness: float = 0.01,
    *,
    name: str = "part",
) -> Body:
    """A flat panel as a thin box whose front face is the painted surface.

    The box lies behind the surface (away from ``normal``), so the distance to it is the
    distance to the painted face.

    Args:
        center: (3,) centre of the painted rectangle [m].
        normal: (3,) normal toward the painter.
        up: (3,) in-plane direction of the ``height`` side (made perpendicular to ``normal``).
        width: extent along ``up x normal`` [m].
        height: extent along ``up`` [m].
        thickness: depth of the box behind the surface [m].
        name: label used in reports.
    """
    c = _frozen(center, (3,), "part.panel.center")
    n = _frozen(normal, (3,), "part.panel.normal")
    u = _frozen(up, (3,), "part.panel.up")
    n = n / np.linalg.norm(n)
    u = u - n * (u @ n)
    if np.linalg.norm(u) < 1e-9:
        raise ScenarioError("part.panel.up", up, "must not be parallel to part.panel.normal")
    u = u / np.linalg.norm(u)
    r = np.cross(u, n)
    w = _positive(width, "part.panel.width")
    h = _positive(height, "part.panel.height")
    t = _positive(thickness, "cell.part_thickness")
    rot = np.column_stack([r, u, n])  # box x along right, y along up, z along normal
    pose = pin.SE3(rot, c - 0.5 * t * n)
    half = np.array([0.5 * w, 0.5 * h, 0.5 * t])
    return Body(name, coal.Box(w, h, t), pose, BodyRole.PART, np.zeros(3), half)


@dataclass(frozen=True, eq=False)
class Cell:
    """The cell: the clearance to keep, the floor and the fixed obstacles.

    Attributes:
        clearance: least distance kept between any two checked bodies [m] (robot links,
            gun, part, obstacles, floor).
        floor: height of the floor in the base frame [m], or ``None`` for no floor.
        obstacles: the fixed obstacles (names unique).
        painting_clearance: least distance kept between the gun and the part on samples
            where the gun is on [m]. Spraying brings the gun to the standoff from the part,
            so only contact is refused there by default (0.0).
    """

    clearance: float = DEFAULT_CLEARANCE
    floor: float | None = None
    obstacles: tuple[Obstacle, ...] = ()
    painting_clearance: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "clearance", _positive(self.clearance, "cell.clearance", allow_zero=True)
        )
        object.__setattr__(
            self,
            "painting_clearance",
            _positive(self.painting_clearance, "cell.painting_clearance", allow_zero=True),
        )
        if self.floor is not None:
            try:
                fl = float(self.floor)
            except (TypeError, ValueError):
                raise ScenarioError("cell.floor", self.floor, "must be a number [m]") from None
            if not math.isfinite(fl):
                raise ScenarioError("cell.floor", self.floor, "must be finite [m]")
            object.__setattr__(self, "floor", fl)
        obstacles = tuple(self.obstacles)
        seen: set[str] = set()
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Obstacle):
                raise ScenarioError(f"cell.obstacles[{i}]", ob, "must be an Obstacle")
            if ob.name in seen:
                raise ScenarioError(
                    f"cell.obstacles[{i}].name",
                    ob.name,
                    "is used twice; obstacle names must be unique",
                )
            seen.add(ob.name)
        object.__setattr__(self, "obstacles", obstacles)

    def bodies(self) -> list[Body]:
        """The obstacles and the floor as collision bodies."""
        out = [ob.body() for ob in self.obstacles]
        if self.floor is not None:
            side = 2 * _FLOOR_HALF_SIDE
            pose = pin.SE3(np.eye(3), np.array([0.0, 0.0, self.floor - 0.5 * _FLOOR_THICKNESS]))
            half = np.array([_FLOOR_HALF_SIDE, _FLOOR_HALF_SIDE, 0.5 * _FLOOR_THICKNESS])
            out.append(
                Body(
                    "floor",
                    coal.Box(side, side, _FLOOR_THICKNESS),
                    pose,
                    BodyRole.FLOOR,
                    np.zeros(3),
                    half,
                )
            )
        return out


def cell_from_mapping(data: Mapping[str, object], base_dir: str | Path = ".") -> Cell:
    """A :class:`Cell` from the plain mapping of a job's ``cell:`` section.

    Keys: ``clearance`` [m], ``floor`` [m], ``painting_clearance`` [m] and ``obstacles``, a
    list of ``{box: {center, size}}``, ``{cylinder: {center, radius, length, axis}}`` or
    ``{mesh: file, xyz, rpy_deg}``, each with a ``name`` (default ``obstacle<i>``). Mesh
    paths are relative to ``base_dir``.

    Raises:
        ScenarioError: naming the field (``cell.obstacles[1].box.size``) of any bad value.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError("cell", data, "must be a mapping")
    known = {"clearance", "floor", "obstacles", "painting_clearance"}
    for key in data:
        if key not in known:
            raise ScenarioError(
                f"cell.{key}", data[key], f"unknown key; valid keys: {', '.join(sorted(known))}"
            )
    raw = data.get("obstacles") or []
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ScenarioError("cell.obstacles", raw, "must be a list")
    obstacles = []
    for i, item in enumerate(raw):
        f = f"cell.obstacles[{i}]"
        if not isinstance(item, Mapping):
            raise ScenarioError(f, item, "must be a mapping with box, cylinder or mesh")
        kinds = [k for k in ("box", "cylinder", "mesh") if k in item]
        if len(kinds) != 1:
            raise ScenarioError(f, item, "must have exactly one of box, cylinder, mesh")
        kind = kinds[0]
        name = str(item.get("name", f"obstacle{i}"))
        spec = item[kind]
        if kind == "mesh":
            path = Path(base_dir) / str(spec)
            obstacles.append(
                Obstacle.mesh(
                    name, path, item.get("xyz", (0, 0, 0)), item.get("rpy_deg", (0, 0, 0)), where=f
                )
            )
            continue
        if not isinstance(spec, Mapping):
            raise ScenarioError(f"{f}.{kind}", spec, "must be a mapping")
        g = f"{f}.{kind}"
        if "center" not in spec:
            raise ScenarioError(f"{g}.center", None, "is missing")
        if kind == "box":
            if "size" not in spec:
                raise ScenarioError(f"{g}.size", None, "is missing")
            obstacles.append(
                Obstacle.box(
                    name,
                    _frozen(spec["center"], (3,), f"{g}.center"),
                    _frozen(spec["size"], (3,), f"{g}.size"),
                    where=g,
                )
            )
        else:
            for key in ("radius", "length"):
                if key not in spec:
                    raise ScenarioError(f"{g}.{key}", None, "is missing")
            obstacles.append(
                Obstacle.cylinder(
                    name,
                    _frozen(spec["center"], (3,), f"{g}.center"),
                    spec["radius"],
                    spec["length"],
                    spec.get("axis", "z"),
                    where=g,
                )
            )
    return Cell(
        clearance=data.get("clearance", DEFAULT_CLEARANCE),  # type: ignore[arg-type]
        floor=data.get("floor"),  # type: ignore[arg-type]
        obstacles=tuple(obstacles),
        painting_clearance=data.get("painting_clearance", 0.0),  # type: ignore[arg-type]
    )
