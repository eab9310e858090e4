"""The collision model: the robot's links and gun, the part, the obstacles and the floor.

:func:`build_collision_model` loads the robot's shapes from its URDF through pinocchio
(``<collision>`` elements; a URDF with none falls back to its ``<visual>`` shapes, each
grown by ``visual_margin``, and says so in :attr:`CollisionModel.notes` and a warning), adds
the fixed bodies of the cell and the part, and lists the pairs to check:

* robot vs robot, for links more than ``skip_joints`` (1) joints apart, less the pairs
  already closer than the clearance at a reference pose (they touch at a joint housing)
  and the pairs in ``ignore_pairs`` (all are listed in :attr:`CollisionModel.excluded`);
* robot vs every fixed body (fixed vs fixed is not checked: nothing moves).

Shapes are grown without changing them: each robot shape has a *padding* [m] (its share of
``visual_margin``) that is added to the distance a pair must keep, which is the distance
between the shapes swept by a sphere of that radius. Mesh links are replaced by their
convex hulls.

The gun: the shapes named in ``gun`` (link names or geometry names) are the gun. On
samples where the gun is on, a gun-vs-part pair keeps only
:attr:`~sprayplan.cell.scene.Cell.painting_clearance` (0 by default: no contact); every
other pair keeps the full clearance on every sample.
"""

from __future__ import annotations

import enum
import os
import sys
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..errors import RobotError
from .scene import Body, BodyRole, Cell

__all__ = [
    "BUILTIN_GUN_SHAPES",
    "BUILTIN_IGNORED_PAIRS",
    "CollisionModel",
    "PairKind",
    "build_collision_model",
    "mesh_search_dirs",
    "resolve_mesh",
]

#: Gun shapes of the built-in robots: the gun body and the nozzle on ``link_6``.
BUILTIN_GUN_SHAPES: dict[str, tuple[str, ...]] = {
    "painter6": ("link_6_2", "link_6_3"),
    "painter6_rail": ("link_6_2", "link_6_3"),
}

#: Robot shape pairs of the built-in robots not to check: painter6's wrist housing on the
#: forearm (``link_4_1``) and the wrist flange shapes (``link_6_0``, ``link_6_1``) are the
#: wrist mechanism's own gap; their visual shapes grown by 10 mm come within 14 mm of each
#: other in about 3 % of wrist poses. The gun shapes stay checked against the housing.
BUILTIN_IGNORED_PAIRS: dict[str, tuple[tuple[str, str], ...]] = {
    "painter6": (("link_4_1", "link_6_0"), ("link_4_1", "link_6_1")),
    "painter6_rail": (("link_4_1", "link_6_0"), ("link_4_1", "link_6_1")),
}

_REVOLUTE = {
    "JointModelRX": 0,
    "JointModelRY": 1,
    "JointModelRZ": 2,
    "JointModelRevoluteUnaligned": -1,
}
_PRISMATIC = {
    "JointModelPX": 0,
    "JointModelPY": 1,
    "JointModelPZ": 2,
    "JointModelPrismaticUnaligned": -1,
}


class PairKind(enum.Enum):
    """What a checked pair joins."""

    SELF = "self"  # two robot links
    ENVIRONMENT = "environment"  # a robot shape and a fixed body
    GUN_PART = "gun-part"  # a gun shape and the part


@dataclass(frozen=True, eq=False)
class CollisionModel:
    """Robot, gun, part and cell as coal shapes, and the pairs to check.

    Geometries ``0 .. n_robot - 1`` are the robot's, placed by pinocchio from ``q``; the
    rest are fixed bodies. ``q`` is a configuration of :attr:`model` (a reduced model's,
    when joints are locked), shape ``(model.nq,)``.

    Attributes:
        model: the pinocchio kinematic model.
        geometry: the pinocchio geometry model with every shape and the checked pairs.
        labels: (n_geoms,) report name of each shape: ``link/shape`` for a robot shape
            (``link_6/link_6_3``), the body name for a fixed one.
        n_robot: how many of the shapes are the robot's.
        padding: (n_geoms,) growth of each shape [m] (``visual_margin`` on shapes taken
            from visuals, else 0).
        pairs: (P, 2) geometry indices of the checked pairs.
        kinds: (P,) the :class:`PairKind` of each pair.
        required_off: (P,) least distance between the two (unpadded) shapes [m] with the
            gun off: clearance plus both paddings.
        required_on: (P,) the same with the gun on (gun-part pairs: painting clearance plus
            paddings).
        weights: (P, nq) motion bound: a joint step ``dq`` moves the two shapes of pair p
            toward each other by at most ``|dq| @ weights[p]`` [m].
        clearance: the cell's clearance [m] (robot vs fixed bodies; robot vs robot unless
            ``self_clearance`` was given).
        painting_clearance: the gun-to-part clearance while spraying [m].
        source: ``"collision"`` or ``"visual"``: which URDF elements gave the robot shapes.
        notes: what the builder assumed (visual fallback, convex hulls), one line each.
        excluded: robot pairs not checked, as ``(label_a, label_b, reason)``.
    """

    model: pin.Model
    geometry: pin.GeometryModel
    labels: tuple[str, ...]
    n_robot: int
    padding: np.ndarray
    pairs: np.ndarray
    kinds: tuple[PairKind, ...]
    required_off: np.ndarray
    required_on: np.ndarray
    weights: np.ndarray
    clearance: float
    painting_clearance: float
    source: str
    notes: tuple[str, ...]
    excluded: tuple[tuple[str, str, str], ...]
    _spheres: tuple = field(repr=False)
    _fk: tuple | None = field(repr=False)
    _data: pin.Data = field(init=False, repr=False)
    _gdata: pin.GeometryData = field(init=False, repr=False)
    _gdata_on: pin.GeometryData = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("padding", "pairs", "required_off", "required_on", "weights"):
            getattr(self, name).setflags(write=False)
        object.__setattr__(self, "_data", self.model.createData())
        gd = self.geometry.createData()
        gd_on = self.geometry.createData()
        for k in range(len(self.pairs)):
            gd.collisionRequests[k].security_margin = float(self.required_off[k])
            gd_on.collisionRequests[k].security_margin = float(self.required_on[k])
            for g in (gd, gd_on):
                g.collisionRequests[k].num_max_contacts = 1
                g.collisionRequests[k].enable_contact = False
        object.__setattr__(self, "_gdata", gd)
        object.__setattr__(self, "_gdata_on", gd_on)

    @property
    def n_pairs(self) -> int:
        """Number of checked pairs."""
        return len(self.pairs)

    @property
    def nq(self) -> int:
        """Size of a configuration."""
        return self.model.nq

    def pair_labels(self, k: int) -> tuple[str, str]:
        """The report names of the two shapes of pair ``k``."""
        a, b = self.pairs[k]
        return self.labels[a], self.labels[b]

    def padded_distances(self, q: np.ndarray, pairs: np.ndarray | None = None) -> np.ndarray:
        """Exact distances between the padded shapes of ``pairs`` at ``q`` [m].

        Args:
            q: (nq,) configuration.
            pairs: indices of the pairs (all if ``None``).

        Returns:
            (len(pairs),) signed distances (negative: penetration depth) [m].
        """
        gm, gd = self.geometry, self._gdata
        pin.updateGeometryPlacements(self.model, self._data, gm, gd, np.asarray(q, float))
        idx = range(len(self.pairs)) if pairs is None else pairs
        out = np.array([pin.computeDistance(gm, gd, int(k)).min_distance for k in idx])
        if len(out) == 0:
            return np.zeros(0)
        pad = self.padding[self.pairs[list(idx)]].sum(axis=1)
        return out - pad

    def is_valid(self, q: np.ndarray, gun_on: bool = False) -> bool:
        """Whether ``q`` keeps every pair's clearance; stops at the first pair that does not.

        One C++ call (pinocchio ``computeCollisions`` with coal security margins).
        """
        gd = self._gdata_on if gun_on else self._gdata
        return not pin.computeCollisions(
            self.model, self._data, self.geometry, gd, np.asarray(q, float), True
        )


# ---------------------------------------------------------------------- building
def build_collision_model(
    urdf: str | Path,
    model: pin.Model,
    *,
    gun: Sequence[str] = (),
    cell: Cell | None = None,
    part: Sequence[Body] = (),
    package_dirs: Sequence[str | Path] = (),
    visual_margin: float = 0.01,
    reference_q: np.ndarray | None = None,
    ignore_pairs: Sequence[tuple[str, str]] = (),
    self_clearance: float | None = None,
    skip_joints: int = 1,
) -> CollisionModel:
    """The collision model of a robot in its cell.

    Args:
        urdf: the robot's URDF file.
        model: the robot's pinocchio model built from that URDF (``Robot.model``; a
            reduced model with locked joints works: ``q`` is then the reduced one).
        gun: the gun's shapes: link names (every shape of the link) or geometry names
            (``link_6_2``); see :data:`BUILTIN_GUN_SHAPES`.
        cell: clearance, floor and obstacles (the default cell if ``None``).
        part: the part's bodies (:func:`~sprayplan.cell.scene.panel_body`,
            :func:`~sprayplan.cell.scene.mesh_body`).
        package_dirs: folders where ``package://NAME/...`` mesh paths are looked up first
            (each holds ``NAME/`` or is ``NAME``); then ``ROS_PACKAGE_PATH``,
            ``AMENT_PREFIX_PATH``, the installed packages and the URDF's own folders
            (:func:`mesh_search_dirs`).
        visual_margin: growth of shapes taken from ``<visual>`` elements [m].
        reference_q: a pose where touching robot pairs are taken to touch always and are
            not checked (the model's neutral pose if ``None``).
        ignore_pairs: further robot pairs not to check, each by link or shape names
            (``("link_4_1", "link_6_0")``); see :data:`BUILTIN_IGNORED_PAIRS`.
        self_clearance: least distance between two robot links [m] (the cell's clearance
            if ``None``).
        skip_joints: robot shapes this many joints apart or fewer along the chain are not
            checked against each other (1: parent and child). Gun shapes are checked
            against every link but their own and its parent's, whatever this is.

    Raises:
        RobotError: the URDF has no shapes, a mesh file of its shapes is found in none of
            the folders of :func:`mesh_search_dirs` (the message names the mesh and the ways
            to point to it), or a name in ``gun`` is neither a link with shapes nor a shape.
    """
    cell = cell or Cell()
    self_clear = cell.clearance if self_clearance is None else float(self_clearance)
    if not self_clear >= 0:
        raise ValueError("self_clearance must be a non-negative length [m]")
    urdf = str(urdf)
    shapes = _robot_shapes(model, urdf, mesh_search_dirs(urdf, package_dirs), visual_margin)
    is_gun = _gun_shapes(shapes, gun, urdf)
    geom, n_robot = shapes.geometry, shapes.n_robot
    bodies = list(cell.bodies()) + list(part)
    names = [b.name for b in bodies]
    if len(set(names)) != len(names):
        raise RobotError(f"fixed body names must be unique, got {names}")
    labels = list(shapes.labels)
    for b in bodies:
        geom.addGeometryObject(pin.GeometryObject(b.name, 0, 0, b.pose, b.geometry))
        labels.append(b.name)
    padding = np.array([shapes.pad] * n_robot + [0.0] * len(bodies))
    pairs, kinds, excluded = _candidate_pairs(
        model, shapes, is_gun, bodies, skip_joints, ignore_pairs
    )
    parts = _Assembly(
        model, geom, tuple(labels), n_robot, padding, shapes, bodies, cell, self_clear,
        _chain(model),
    )  # fmt: skip
    first = parts.assemble(pairs, kinds, excluded)
    q_ref = pin.neutral(model) if reference_q is None else np.asarray(reference_q, float)
    d = first.padded_distances(q_ref)
    keep = []
    for k, (a, b) in enumerate(pairs):
        if kinds[k] is PairKind.SELF and d[k] < self_clear:
            excluded.append(
                (labels[a], labels[b], f"{d[k] * 1e3:.1f} mm apart at the reference pose")
            )
        else:
            keep.append(k)
    return parts.assemble([pairs[k] for k in keep], [kinds[k] for k in keep], excluded)


@dataclass(frozen=True, eq=False)
class _RobotShapes:
    """The robot's shapes in the geometry model, and what the pairs need of each."""

    geometry: pin.GeometryModel
    n_robot: int
    source: str  # "collision" or "visual"
    pad: float  # growth of every robot shape [m] (visual shapes only)
    notes: tuple[str, ...]
    spheres: Any  # the sphere covers of the robot's shapes (:func:`_sphere_covers`)
    shape_names: tuple[str, ...]
    links: tuple[str, ...]
    labels: tuple[str, ...]  # "link/shape"
    joints: tuple[int, ...]  # each shape's parent joint


def _robot_shapes(model: pin.Model, urdf: str, search: list, visual_margin: float) -> _RobotShapes:
    """The URDF's collision shapes (its visual ones, grown, without), meshes as convex hulls."""
    notes: list[str] = []
    geom = _geometry(model, urdf, "collision", search)
    source, pad = "collision", 0.0
    if geom.ngeoms == 0:
        geom = _geometry(model, urdf, "visual", search)
        source, pad = "visual", float(visual_margin)
        msg = (
            f"{Path(urdf).name} has no <collision> shapes: its <visual> shapes, grown by "
            f"{pad * 1e3:.3g} mm, stand for them"
        )
        notes.append(msg)
        warnings.warn(msg, stacklevel=3)
    if geom.ngeoms == 0:
        raise RobotError(f"{Path(urdf).name}: no <collision> or <visual> shapes to check")
    n_robot = geom.ngeoms
    hulls = []
    for i in range(n_robot):
        obj = geom.geometryObjects[i]
        g = obj.geometry
        if isinstance(g, coal.BVHModelBase):
            g.buildConvexRepresentation(False)
            obj.geometry = g.convex
            geom.geometryObjects[i] = obj
            hulls.append(obj.name)
    if hulls:
        notes.append(f"mesh shapes checked as their convex hulls: {', '.join(hulls)}")
    # (read everything needed from the robot's objects now: the Python objects are views
    # into pinocchio's vector, which moves when the fixed bodies are added)
    robot_objs = [geom.geometryObjects[i] for i in range(n_robot)]
    shape_names = tuple(o.name for o in robot_objs)
    links = tuple(model.frames[o.parentFrame].name for o in robot_objs)
    return _RobotShapes(
        geometry=geom,
        n_robot=n_robot,
        source=source,
        pad=pad,
        notes=tuple(notes),
        spheres=_sphere_covers(robot_objs, pad),
        shape_names=shape_names,
        links=links,
        labels=tuple(f"{link}/{name}" for link, name in zip(links, shape_names, strict=True)),
        joints=tuple(int(o.parentJoint) for o in robot_objs),
    )


def _gun_shapes(shapes: _RobotShapes, gun: Sequence[str], urdf: str) -> list[bool]:
    """Per robot shape: whether it belongs to the gun (named by its link or its own name)."""
    gun_set = set(gun)
    links, shape_names = shapes.links, shapes.shape_names
    unknown = sorted(gun_set - (set(links) | set(shape_names)))
    if unknown:
        raise RobotError(
            f"gun shape(s) {', '.join(unknown)} not in {Path(urdf).name}; links with shapes: "
            f"{', '.join(dict.fromkeys(links))}; shapes: {', '.join(shape_names)}"
        )
    return [n in gun_set or link in gun_set for n, link in zip(shape_names, links, strict=True)]


def _candidate_pairs(
    model: pin.Model,
    shapes: _RobotShapes,
    is_gun: list[bool],
    bodies: list[Body],
    skip_joints: int,
    ignore_pairs: Sequence[tuple[str, str]],
) -> tuple[list[tuple[int, int]], list[PairKind], list[tuple[str, str, str]]]:
    """The pairs to check (robot to robot, robot to fixed body), and those left out, why."""
    n_robot, joints, labels = shapes.n_robot, shapes.joints, shapes.labels
    ignore = {frozenset(p) for p in ignore_pairs}
    pairs: list[tuple[int, int]] = []
    kinds: list[PairKind] = []
    excluded: list[tuple[str, str, str]] = []
    for a in range(n_robot):
        for b in range(a + 1, n_robot):
            gap = _joint_gap(model, joints[a], joints[b])
            near = 1 if (is_gun[a] or is_gun[b]) else skip_joints
            if gap is not None and gap <= near:
                why = "one link" if gap == 0 else f"{gap} joint(s) apart"
                excluded.append((labels[a], labels[b], why))
                continue
            names_a = (shapes.links[a], shapes.shape_names[a])
            names_b = (shapes.links[b], shapes.shape_names[b])
            if any(frozenset((x, y)) in ignore for x in names_a for y in names_b):
                excluded.append((labels[a], labels[b], "ignored by request"))
                continue
            pairs.append((a, b))
            kinds.append(PairKind.SELF)
    for a in range(n_robot):
        if joints[a] == 0:
            continue  # fixed to the base: never moves
        for k, body in enumerate(bodies):
            gun_part = is_gun[a] and body.role is BodyRole.PART
            pairs.append((a, n_robot + k))
            kinds.append(PairKind.GUN_PART if gun_part else PairKind.ENVIRONMENT)
    return pairs, kinds, excluded


@dataclass(frozen=True, eq=False)
class _Assembly:
    """Everything a :class:`CollisionModel` is made of but its pairs."""

    model: pin.Model
    geometry: pin.GeometryModel
    labels: tuple[str, ...]
    n_robot: int
    padding: np.ndarray
    shapes: _RobotShapes
    bodies: list[Body]
    cell: Cell
    self_clear: float
    fk: Any

    def assemble(self, pairs, kinds, excluded) -> CollisionModel:
        """The model checking ``pairs`` (of ``kinds``), ``excluded`` listed as left out."""
        cell, padding, geom = self.cell, self.padding, self.geometry
        arr = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        padsum = padding[arr].sum(axis=1) if len(arr) else np.zeros(0)
        self_pair = np.array([k is PairKind.SELF for k in kinds], bool)
        req_off = np.where(self_pair, self.self_clear, cell.clearance) + padsum
        req_on = np.where(
            [k is PairKind.GUN_PART for k in kinds], cell.painting_clearance + padsum, req_off
        )
        spheres = self.shapes.spheres
        weights = _pair_weights(self.model, arr, list(self.shapes.joints), spheres, self.n_robot)
        geom.removeAllCollisionPairs()
        for a, b in pairs:
            geom.addCollisionPair(pin.CollisionPair(int(a), int(b)))
        return CollisionModel(
            model=self.model,
            geometry=geom,
            labels=self.labels,
            n_robot=self.n_robot,
            padding=padding,
            pairs=arr,
            kinds=tuple(kinds),
            required_off=req_off,
            required_on=np.asarray(req_on, float),
            weights=weights,
            clearance=cell.clearance,
            painting_clearance=cell.painting_clearance,
            source=self.shapes.source,
            notes=self.shapes.notes,
            excluded=tuple(excluded),
            _spheres=(spheres, _body_boxes(self.bodies)),
            _fk=self.fk,
        )


# ---------------------------------------------------------------------- bounds
# ---------------------------------------------------------------------- meshes
def mesh_search_dirs(
    urdf: str | Path, package_dirs: Sequence[str | Path] = ()
) -> list[tuple[str, Path]]:
    """Where the ``package://NAME/...`` mesh paths of ``urdf`` are looked up, in order.

    As ROS tools do: ``package_dirs`` (a job's ``robot_packages``), the folders of
    ``ROS_PACKAGE_PATH``, the ``share`` folders of ``AMENT_PREFIX_PATH``, the installed
    packages that ship robot descriptions (``share`` of this Python's prefix and of the
    ``cmeel`` wheels, where example-robot-data installs, and ``example_robot_data``'s own
    folder), and the URDF's folder and the folders above it.

    Returns:
        ``(origin, folder)`` pairs; ``origin`` names where the folder comes from.
    """
    out: list[tuple[str, Path]] = [("robot_packages", Path(d)) for d in package_dirs]
    for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if d:
            out.append(("ROS_PACKAGE_PATH", Path(d)))
    for d in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if d:
            out.append(("AMENT_PREFIX_PATH", Path(d) / "share"))
    out.extend(("installed packages", d) for d in _installed_share_dirs())
    here = Path(urdf).resolve().parent
    out.extend(("beside the URDF", d) for d in (here, *list(here.parents)[:3]))
    seen: set[Path] = set()
    unique = []
    for origin, d in out:
        if d not in seen and d.is_dir():
            seen.add(d)
            unique.append((origin, d))
    return unique


def _installed_share_dirs() -> list[Path]:
    """``share`` folders of installed packages that ship robot descriptions."""
    dirs = [Path(sys.prefix) / "share"]
    for entry in sys.path:
        if entry.endswith("site-packages"):
            dirs.append(Path(entry) / "cmeel.prefix" / "share")
    try:  # example-robot-data's Python module, where installed: its robots' package folder
        from example_robot_data.path import EXAMPLE_ROBOT_DATA_MODEL_DIR  # type: ignore
    except Exception:  # not installed (its cmeel wheel's share folder is listed above)
        pass
    else:
        dirs.append(Path(EXAMPLE_ROBOT_DATA_MODEL_DIR).parent.parent)
    return dirs


def resolve_mesh(
    filename: str, urdf: str | Path, search: Sequence[tuple[str, Path]]
) -> Path | None:
    """The file a URDF ``<mesh filename>`` names, or ``None`` if it is in none of ``search``.

    ``package://NAME/REST`` is ``FOLDER/NAME/REST`` (a folder holding the package),
    ``FOLDER/REST`` (a folder that is the package, named ``NAME``) or, for a folder beside the
    URDF, ``FOLDER/REST`` (the URDF copied with the package's folders); ``file://PATH`` and
    plain paths are read relative to the URDF's folder.
    """
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://") :].partition("/")
        for origin, d in search:
            tries = [d / name / rest]
            if d.name == name or origin == "beside the URDF":
                tries.append(d / rest)
            for path in tries:
                if path.is_file():
                    return path
        return None
    path = Path(filename.removeprefix("file://")).expanduser()
    path = path if path.is_absolute() else Path(urdf).resolve().parent / path
    return path if path.is_file() else None


def _geometry(
    model: pin.Model, urdf: str, kind: str, search: Sequence[tuple[str, Path]]
) -> pin.GeometryModel:
    """The URDF's ``<collision>`` or ``<visual>`` shapes, each mesh at its resolved file.

    The URDF's text is given to pinocchio with every ``<mesh filename>`` of ``kind`` replaced
    by the absolute path :func:`resolve_mesh` finds; a mesh found nowhere is a
    :class:`RobotError` naming it and the ways to point to it.
    """
    root = ET.parse(urdf).getroot()
    for link in root.iter("link"):
        for shape in link.iter(kind):
            for mesh in shape.iter("mesh"):
                filename = mesh.get("filename", "")
                path = resolve_mesh(filename, urdf, search)
                if path is None:
                    raise RobotError(_missing_mesh(urdf, link.get("name", "?"), filename, search))
                mesh.set("filename", str(path))
    text = ET.tostring(root, encoding="unicode")
    geom_type = pin.GeometryType.COLLISION if kind == "collision" else pin.GeometryType.VISUAL
    return pin.buildGeomFromUrdfString(model, text, geom_type)


def _missing_mesh(urdf: str, link: str, filename: str, search: Sequence[tuple[str, Path]]) -> str:
    """One line: the mesh not found, where it was looked for, how to point to it."""
    origins = dict.fromkeys(origin for origin, _ in search)
    looked = ", ".join(
        f"{o} ({', '.join(str(d) for x, d in search if x == o)})"
        if o in ("robot_packages", "ROS_PACKAGE_PATH")
        else o
        for o in origins
    )
    if filename.startswith("package://"):
        name = filename[len("package://") :].partition("/")[0]
        how = (
            f"list the folder that holds {name}/ under robot_packages: in the job or scenario, "
            "or in ROS_PACKAGE_PATH"
        )
    else:
        how = f"put it at that path relative to {Path(urdf).name}"
    return (
        f"{Path(urdf).name}: mesh {filename} of link {link} not found (looked in: "
        f"{looked or 'nowhere'}); {how}"
    )


def _joint_gap(model: pin.Model, ja: int, jb: int) -> int | None:
    """Joints between ``ja`` and ``jb`` when one is an ancestor of the other, else ``None``."""
    lo, hi = sorted((ja, jb))
    gap, j = 0, hi
    while j > lo:
        j = int(model.parents[j])
        gap += 1
    return gap if j == lo else None


def _sphere_covers(objs: Sequence[pin.GeometryObject], pad: float) -> list:
    """Per robot shape: (joint, centres (s, 3) in the joint frame [m], radii (s,) [m]).

    The spheres hold the shape grown by ``pad``: a quick lower bound of its distances.
    """
    out = []
    for o in objs:
        g = o.geometry
        if isinstance(g, coal.Box):
            half = np.array(g.halfSide)
            round_ = 0.0
        elif isinstance(g, coal.Cylinder):
            half = np.array([g.radius, g.radius, g.halfLength])
            round_ = 1.0
        elif isinstance(g, coal.Capsule):
            half = np.array([g.radius, g.radius, g.halfLength + g.radius])
            round_ = 1.0
        elif isinstance(g, coal.Sphere):
            half = np.full(3, g.radius)
            round_ = 0.0
        else:  # convex hull or anything else: its local AABB
            g.computeLocalAABB()
            lo, hi = np.array(g.aabb_local.min_), np.array(g.aabb_local.max_)
            M = o.placement * pin.SE3(np.eye(3), 0.5 * (lo + hi))
            out.append(_cover(int(o.parentJoint), M, 0.5 * (hi - lo), 0.0, pad))
            continue
        out.append(_cover(int(o.parentJoint), o.placement, half, round_, pad))
    return out


def _cover(joint: int, M: pin.SE3, half: np.ndarray, round_: float, pad: float) -> tuple:
    axis = int(np.argmax(half))
    others = [i for i in range(3) if i != axis]
    cross = half[others]
    k = int(np.clip(np.ceil(half[axis] / max(cross.max(), 1e-9)), 1, 8))
    piece = half[axis] / k
    if round_ and axis == 2:
        r = np.hypot(cross.max(), piece)  # a slice of a cylinder
    else:
        r = np.sqrt(cross[0] ** 2 + cross[1] ** 2 + piece**2)
    offs = (np.arange(k) + 0.5) * 2 * piece - half[axis]
    local = np.zeros((k, 3))
    local[:, axis] = offs
    centres = local @ M.rotation.T + M.translation
    return joint, centres, np.full(k, r + pad)


def _body_boxes(bodies: Sequence[Body]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bounding boxes of the fixed bodies: centres (m, 3), rotations (m, 3, 3), halves (m, 3)."""
    c = np.array([b.pose.act(np.asarray(b.bound_center, float)) for b in bodies]).reshape(-1, 3)
    r = np.array([b.pose.rotation for b in bodies]).reshape(-1, 3, 3)
    h = np.array([b.bound_half for b in bodies]).reshape(-1, 3)
    return c, r, h


def _chain(model: pin.Model) -> tuple | None:
    """Joint data for batched forward kinematics, or ``None`` if a joint is not 1-dof."""
    out = []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        name = jm.shortname()
        if name in _REVOLUTE:
            kind, i = "R", _REVOLUTE[name]
        elif name in _PRISMATIC:
            kind, i = "P", _PRISMATIC[name]
        else:
            return None
        axis = np.eye(3)[i] if i >= 0 else np.array(jm.extract().axis, float)
        M = model.jointPlacements[j]
        out.append(
            (
                int(model.parents[j]),
                kind,
                axis,
                np.array(M.rotation),
                np.array(M.translation),
                int(jm.idx_q),
            )
        )
    return tuple(out)


def joint_poses(cm: CollisionModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World poses of every joint frame for many configurations.

    Args:
        cm: the collision model.
        q: (n, nq) configurations.

    Returns:
        rotations (n, njoints, 3, 3) and translations (n, njoints, 3) [m]; joint 0 is the
        base.
    """
    q = np.atleast_2d(np.asarray(q, float))
    n = len(q)
    nj = cm.model.njoints
    R = np.empty((n, nj, 3, 3))
    t = np.empty((n, nj, 3))
    R[:, 0] = np.eye(3)
    t[:, 0] = 0.0
    if cm._fk is None:  # not a chain of 1-dof joints: pinocchio, one at a time
        data = cm.model.createData()
        for s in range(n):
            pin.forwardKinematics(cm.model, data, q[s])
            for j in range(1, nj):
                R[s, j] = data.oMi[j].rotation
                t[s, j] = data.oMi[j].translation
        return R, t
    for j, (parent, kind, axis, Rp, tp, iq) in enumerate(cm._fk, start=1):
        Rpar, tpar = R[:, parent], t[:, parent]
        Rj = Rpar @ Rp
        tj = tpar + Rpar @ tp
        x = q[:, iq]
        if kind == "R":
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            s, c = np.sin(x)[:, None, None], np.cos(x)[:, None, None]
            Rq = np.eye(3) + s * K + (1 - c) * (K @ K)
            R[:, j] = Rj @ Rq
            t[:, j] = tj
        else:
            R[:, j] = Rj
            t[:, j] = tj + (Rj @ axis) * x[:, None]
    return R, t


def _pair_weights(
    model: pin.Model, pairs: np.ndarray, joints: list[int], spheres: list, n_robot: int
) -> np.ndarray:
    """(P, nq) bound on how far pair p's shapes approach per unit step of each joint.

    For a shape on joint J and a revolute joint j on its chain, a step dq_j moves any of
    its points by at most |dq_j| times the point's distance from joint j's origin, which is
    at most the sum of the joint offsets from j down to J (plus the travel of prismatic
    joints between) plus the reach of the shape's spheres about J's origin. A prismatic
    step moves it by |dq|. Joints that both shapes of a pair hang from move them together
    and do not change their distance: they get weight 0.
    """
    nq = model.nq
    lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)

    def chain(J: int) -> list[int]:
        out = []
        while J > 0:
            out.append(J)
            J = int(model.parents[J])
        return out  # J first, then toward the base

    def offset(k: int) -> float:
        return float(np.linalg.norm(model.jointPlacements[k].translation))

    def travel(k: int) -> float:
        jm = model.joints[k]
        if jm.shortname() in _PRISMATIC:
            i = jm.idx_q
            span = max(abs(lo[i]), abs(hi[i]))
            return span if np.isfinite(span) else 1e3
        return 0.0

    def shape_weights(g: int) -> dict[int, float]:
        J, centres, radii = spheres[g]
        reach = float(np.max(np.linalg.norm(centres, axis=1) + radii))
        ch = chain(J)
        w: dict[int, float] = {}
        dist = reach
        for idx, j in enumerate(ch):
            if idx > 0:
                below = ch[idx - 1]
                dist += offset(below) + travel(below)
            w[j] = 1.0 if model.joints[j].shortname() in _PRISMATIC else dist
        return w

    cache = {g: shape_weights(g) for g in range(n_robot)}
    W = np.zeros((len(pairs), nq))
    for p, (a, b) in enumerate(pairs):
        wa = cache[a]
        wb = cache[b] if b < n_robot else {}
        common = set(wa) & set(wb)
        for w in (wa, wb):
            for j, v in w.items():
                if j not in common:
                    jm = model.joints[j]
                    W[p, jm.idx_q] += v
    return W
