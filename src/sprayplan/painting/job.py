"""Paint job files: YAML in, a validated :class:`Job` in SI units out.

A job names the robot, the part, the brush, the raster, the gun, the approach and the limits
(see ``jobs/`` and the README). It shares the robot, tool, locked-joint, limits,
joint-position and timing fields with a scenario file and reads them the same way
(:mod:`sprayplan.scenario`: ``seed_q``/``home_q`` and ``limits.joint_*`` in SI units per
joint type beside the ``*_deg`` ones; a locked joint is held where ``seed_q``, else
``home_q``, puts it); every user error is a :class:`~sprayplan.errors.ScenarioError` naming
the dotted field and its line.

.. code-block:: yaml

    robot: painter6
    seed_q_deg: [0, 30, 0, -40, 60, -40]
    home_q_deg: [0, 0, 10, -40, 60, -40]   # the program starts and ends here, at rest
    part:
      panel: {center: [2.0, 0.2, 1.35], normal: [-1, 0, 0], up: [0, 0, 1],
              width: 1.8, height: 0.7}     # m
      # or: mesh: door.stl (relative to this file), pose: {xyz: [...], rpy_deg: [...]}
    brush: {fan_width: 0.25, standoff: 0.20, overlap: 0.5}   # + film fields, see below
    raster: {direction: horizontal, overspray: 0.10}
    gun: {on_delay: 0.03, off_delay: 0.03}
    approach: {clearance: 0.15}
    limits: {speed: 0.8, joint_acceleration_deg: 540}

Film fields of ``brush`` (:mod:`sprayplan.painting.film.deposition`): ``fan_depth`` [m],
``beta_width``, ``beta_depth``, and either ``build_rate_um_s`` or ``target_thickness_um``;
``film: {spacing: 0.005, margin: null}`` sets the evaluation grid [m] (margin: fan_width/2).
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..cell import Cell, cell_from_mapping
from ..controller import ControllerSettings, read_controller
from ..errors import ScenarioError
from ..kinematics.robot import Robot
from ..planning.limits import Limits
from ..planning.results import PlannerSettings
from ..scenario import (
    check_timing,
    read_limits,
    read_robot_and_positions,
    read_timing,
    relative_base,
)
from ..yamldoc import Reader, describe, read_document
from .part.kinds import MeshPart, Panel, union_part
from .settings import Approach, Brush, GunTiming, Raster, Spec, SprayPattern
from .toolpath.pitch import (
    StrokeLayout,
    edge_extension,
    overlap_advice,
    plan_layout,
    speed_for_thickness,
)
from .toolpath.raster import RasterPath, lay_raster
from .toolpath.strokes import Assembly, across_extent

__all__ = ["Job", "FilmGrid", "load_job", "is_job_file"]

_TOP_REQUIRED = ("robot", "part", "brush", "limits")
_TOP_OPTIONAL = (
    "tcp_frame",
    "tool",
    "locked_joints",
    "seed_q",
    "seed_q_deg",
    "home_q",
    "home_q_deg",
    "raster",
    "gun",
    "approach",
    "sample_time",
    "output_dt",
    "film",
    "spec",
    "cell",
    "robot_packages",
    "controller",
)
_BRUSH_REQUIRED = ("fan_width", "standoff")
_BRUSH_OPTIONAL = (
    "overlap",
    "fan_depth",
    "beta_width",
    "beta_depth",
    "build_rate_um_s",
    "target_thickness_um",
)
_PANEL_FIELDS = ("center", "normal", "up", "width", "height")
_PART_FIELDS = ("panel", "mesh", "pose", "view_direction", "units", "coverage")
#: Least share of the part's area the gun-on fans must reach (``part.coverage``).
DEFAULT_COVERAGE = 0.98


@dataclass(frozen=True)
class FilmGrid:
    """Where the film is evaluated.

    Attributes:
        spacing: grid spacing on the part's surface [m].
        margin: edge band left out of the figures [m]; ``None``: half the fan width.
    """

    spacing: float = 0.005
    margin: float | None = None


@dataclass(frozen=True, eq=False)
class Job:
    """A validated paint job, in SI units.

    Attributes:
        name: the file stem.
        source: the job file.
        robot: the robot, its TCP frame at the gun tip, the ``locked_joints`` removed.
        part: the part to paint.
        brush: fan width, standoff, overlap (the tool-path geometry).
        spray: the spray pattern (the film model).
        raster: stroke direction and overspray.
        gun: trigger lead and lag.
        approach: clearance and blend of the approach and retract.
        limits: TCP (painting) speed and joint limits.
        settings: planner settings (``sample_time``, ``output_dt``).
        seed_q: (n,) IK seed [rad or m per joint] (``home_q`` if not given).
        home_q: (n,) where the program starts and ends [rad or m] (the robot's home if not
            given).
        film: where the film is evaluated.
        spec: the film the program is planned for, or ``None``.
        layout: how the pitch and the outer strokes were chosen (``None``: the job fixed
            ``brush.overlap``).
        paint_speed: the TCP speed along the strokes [m/s]: ``limits.speed`` (the fastest
            allowed), or, when the job gives the gun's flow (``brush.build_rate_um_s``) and a
            spec, the speed that lays ``spec.thickness_um`` (at most ``limits.speed``).
        flow_given: the job gives ``brush.build_rate_um_s`` (the planner then sets the
            speed); otherwise the planner sets the build rate (calibrated on the part).
        target_thickness_um: ``brush.target_thickness_um`` of a job without a spec [µm]: the
            build rate is calibrated on the part to it, as to a spec's thickness (``None``
            with a spec, whose thickness is the target, or without a target).
        cell: the floor and obstacles around the part, and the clearance every body keeps
            (``cell:``; the defaults without it: 20 mm, no floor, no obstacles).
        surfaces: the surfaces, in the order painted, each with its raster, when ``part``
            lists several (``part`` is then their union); ``None`` for one part.
        coverage: ``part.coverage``, the least share of the part's area some gun-on fan
            footprint must reach (default 0.98; the film band is ``spec.coverage``).
        controller: the ``controller:`` section (how a controller program is written), or
            ``None`` without one.
    """

    name: str
    source: Path
    robot: Robot
    part: Panel | MeshPart
    brush: Brush
    spray: SprayPattern
    raster: Raster
    gun: GunTiming
    approach: Approach
    limits: Limits
    settings: PlannerSettings
    seed_q: np.ndarray | None
    home_q: np.ndarray | None
    film: FilmGrid
    spec: Spec | None = None
    layout: StrokeLayout | None = None
    paint_speed: float | None = None
    flow_given: bool = False
    target_thickness_um: float | None = None
    coverage: float = DEFAULT_COVERAGE
    cell: Cell = Cell()
    surfaces: Assembly | None = None
    controller: ControllerSettings | None = None

    @property
    def film_target_um(self) -> float | None:
        """The film mean the program is calibrated to [µm]: the spec's, or the brush's target."""
        return self.spec.thickness_um if self.spec is not None else self.target_thickness_um

    @property
    def paint_limits(self) -> Limits:
        """The limits the program is planned with: ``limits`` at :attr:`paint_speed`."""
        if self.paint_speed is None or self.paint_speed == self.limits.speed:
            return self.limits
        return dataclasses.replace(self.limits, speed=self.paint_speed)

    def raster_path(self) -> RasterPath:
        """The joined strokes over the part (``auto``: the horizontal raster's)."""
        part = self.part if self.surfaces is None else self.surfaces
        return lay_raster(part, self.brush, self.raster)


def is_job_file(path: str | os.PathLike[str]) -> bool:
    """True when the YAML file at ``path`` has a top-level ``part`` (a job, not a scenario)."""
    try:
        data, _ = read_document(Path(path), "job")
    except ScenarioError:
        return False
    return isinstance(data, dict) and "part" in data


def _number(rd: Reader, block: dict[str, Any], keys: list, name: str, unit: str, **kw) -> Any:
    if block.get(name) is None:
        return None
    return rd.number(block[name], [*keys, name], unit, **kw)


def _read_parts(rd: Reader, value: object, base: Path) -> tuple[Panel | MeshPart, Assembly | None]:
    """``part``: one part, or a list of them painted in the listed order.

    Each item of a list is a part's mapping that may carry its own ``raster``; the part the
    film, the coverage and the cell see is then their union (:func:`~.part.union_part`).
    """
    if not isinstance(value, list):
        return _read_part(rd, value, base), None
    if not value:
        raise rd.fail(["part"], value, "lists no surface: give a mesh or a panel, or several")
    surfaces, rasters = [], []
    for i, item in enumerate(value):
        surfaces.append(_read_part(rd, item, base, ["part", i], (*_PART_FIELDS[:-1], "raster")))
        raw = item.get("raster")
        rasters.append(None if raw is None else _read_raster(rd, raw, ["part", i, "raster"]))
    whole = union_part(surfaces)
    return whole, Assembly(tuple(surfaces), tuple(rasters), whole)


def _read_part(
    rd: Reader,
    value: object,
    base: Path,
    at: list | None = None,
    fields: tuple[str, ...] = _PART_FIELDS,
) -> Panel | MeshPart:
    at = ["part"] if at is None else at
    part = rd.mapping(value, at, (), fields)
    has_panel, has_mesh = part.get("panel") is not None, part.get("mesh") is not None
    if has_panel == has_mesh:
        raise rd.fail(at, value, "give exactly one of panel: {...} or mesh: FILE")
    if has_panel:
        panel = rd.mapping(part["panel"], [*at, "panel"], _PANEL_FIELDS, ())
        keys = [*at, "panel"]
        vec = {
            k: rd.numbers(panel[k], [*keys, k], 3, "m" if k == "center" else "-", "x, y, z")
            for k in ("center", "normal", "up")
        }
        size = {k: rd.number(panel[k], [*keys, k], "m") for k in ("width", "height")}
        return Panel(vec["center"], vec["normal"], vec["up"], size["width"], size["height"])
    mesh = rd.string(part["mesh"], [*at, "mesh"], "a mesh file (STL, OBJ or PLY)")
    xyz, rpy = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    if part.get("pose") is not None:
        pose = rd.mapping(part["pose"], [*at, "pose"], (), ("xyz", "rpy_deg"))
        if pose.get("xyz") is not None:
            xyz = tuple(rd.numbers(pose["xyz"], [*at, "pose", "xyz"], 3, "m", "x, y, z"))
        if pose.get("rpy_deg") is not None:
            rpy = tuple(rd.numbers(pose["rpy_deg"], [*at, "pose", "rpy_deg"], 3, "deg", "r, p, y"))
    view = None
    if part.get("view_direction") is not None:
        view = rd.numbers(part["view_direction"], [*at, "view_direction"], 3, "-", "x, y, z")
    units = "m"
    if part.get("units") is not None:
        units = rd.string(part["units"], [*at, "units"], "m, cm, mm or in")
    return MeshPart.load(base / Path(mesh).expanduser(), xyz, rpy, view, units)


def _read_coverage(rd: Reader, value: object) -> float:
    """``part.coverage``: a share in (0, 1]."""
    if not isinstance(value, dict) or value.get("coverage") is None:
        return DEFAULT_COVERAGE
    share = rd.number(value["coverage"], ["part", "coverage"], "-")
    if share > 1.0:
        raise rd.fail(["part", "coverage"], share, "must be a share in (0, 1]")
    return share


def _check_size(job: Job, step: float = 0.002) -> None:
    """Refuse a part whose path would exceed 5 M samples (before laying any stroke)."""
    job.part.check_size(job.brush.pitch, step, job.raster.overspray)


def _read_cell(rd: Reader, value: object, base: Path) -> Cell:
    if value is None:
        return Cell()
    try:
        return cell_from_mapping(value, base)
    except ScenarioError as exc:  # name the line in the job file, as every other field
        keys: list = []
        for part in str(exc.field).replace("]", "").replace("[", ".").split("."):
            if part:
                keys.append(int(part) if part.isdigit() else part)
        raise rd.fail(keys, exc.value, exc.reason) from None


def _read_spec(rd: Reader, value: object) -> Spec | None:
    if value is None:
        return None
    s = rd.mapping(value, ["spec"], ("thickness_um",), ("tolerance", "coverage"))
    kw = {}
    for name, unit in (("tolerance", "-"), ("coverage", "-")):
        if s.get(name) is not None:
            kw[name] = rd.number(s[name], ["spec", name], unit, positive=False)
    thickness = rd.number(s["thickness_um"], ["spec", "thickness_um"], "um")
    return Spec(thickness, **kw)


def _read_brush(
    rd: Reader,
    value: object,
    limits: Limits,
    spec: Spec | None,
    part: Panel | MeshPart,
    raster: Raster,
) -> tuple[Brush, SprayPattern, Raster, StrokeLayout | None, float, bool, float | None]:
    """The brush, spray, raster (with the layout), layout, speed, flow and target.

    The speed is the TCP speed along the strokes [m/s]; the flow is whether the job gives
    ``brush.build_rate_um_s``; the target is ``brush.target_thickness_um`` without a spec
    [µm] (``None`` with a spec).
    """
    keys = ["brush"]
    b = rd.mapping(value, keys, _BRUSH_REQUIRED, _BRUSH_OPTIONAL)
    fan = rd.number(b["fan_width"], [*keys, "fan_width"], "m")
    standoff = rd.number(b["standoff"], [*keys, "standoff"], "m")
    has_rate = b.get("build_rate_um_s") is not None
    if has_rate and b.get("target_thickness_um") is not None:
        raise rd.fail(keys, value, "give build_rate_um_s or target_thickness_um, not both")
    fields: dict[str, Any] = {"fan_width": fan, "standoff": standoff}
    for name, unit in (("fan_depth", "m"), ("beta_width", "-"), ("beta_depth", "-")):
        x = _number(rd, b, keys, name, unit)
        if x is not None:
            fields[name] = x
    shape = SprayPattern(**fields)  # the profile: what the pitch is chosen for
    target = _number(rd, b, keys, "target_thickness_um", "um")
    target_alone = target if spec is None else None
    if spec is not None:
        if target is not None and not math.isclose(target, spec.thickness_um, rel_tol=1e-9):
            raise rd.fail(
                [*keys, "target_thickness_um"],
                b["target_thickness_um"],
                f"differs from spec.thickness_um ({spec.thickness_um:g} um); give one of them",
            )
        target = None if has_rate else spec.thickness_um
    layout = None
    if b.get("overlap") is not None:
        overlap = rd.number(b["overlap"], [*keys, "overlap"], "-", positive=False)
        advice = None
        if 0.0 <= overlap < 1.0:  # (out of range: Brush says so)
            advice = overlap_advice(shape, overlap, spec.tolerance if spec else 0.10)
        if advice is not None:
            line = rd.line([*keys, "overlap"])
            warnings.warn(advice + (f" (line {line})" if line else ""), UserWarning, stacklevel=4)
    else:  # the planner chooses the pitch (and, for a spec, the outer strokes)
        extent = across_extent(part, raster)
        layout = plan_layout(shape, extent, spec, fixed_edge=raster.edge_offset is not None)
        overlap = layout.overlap
        if layout.edge_offset is not None:
            raster = dataclasses.replace(raster, edge_offset=layout.edge_offset)
    brush = Brush(fan, standoff, overlap)
    speed = limits.speed
    if target is not None:
        spray = SprayPattern.for_target_thickness(target, limits.speed, brush.pitch, **fields)
    else:
        rate = _number(rd, b, keys, "build_rate_um_s", "um/s")
        spray = SprayPattern(**fields, **({} if rate is None else {"build_rate_um_s": rate}))
        if spec is not None:  # the flow is given: the speed lays the thickness
            speed = speed_for_thickness(spray, brush.pitch, spec.thickness_um)
            speed = min(speed, limits.speed)
    return brush, spray, raster, layout, speed, has_rate, target_alone


def _read_raster(rd: Reader, value: object, at: list | None = None) -> Raster:
    at = ["raster"] if at is None else at
    if value is None:
        return Raster("auto")
    r = rd.mapping(value, at, (), ("direction", "overspray", "edge_offset"))
    direction: Any = "auto"  # chosen by planning (horizontal on a panel)
    if r.get("direction") is not None:
        d = r["direction"]
        if isinstance(d, list):
            direction = tuple(rd.numbers(d, [*at, "direction"], 3, "-", "x, y, z"))
        elif isinstance(d, str):
            direction = d.strip()
        else:
            raise rd.fail(
                [*at, "direction"],
                d,
                f"must be auto, horizontal, vertical or [x, y, z], got {describe(d)}",
            )
    overspray = _number(rd, r, at, "overspray", "m", positive=False)
    edge = _number(rd, r, at, "edge_offset", "m", positive=False)
    return Raster(direction, 0.10 if overspray is None else overspray, edge)


def _read_settings(rd: Reader, value: object, cls: type, block: str, names: tuple) -> Any:
    if value is None:
        return cls()
    fields = rd.mapping(value, [block], (), names)
    kwargs = {}
    for name in names:
        if fields.get(name) is not None:
            kwargs[name] = rd.number(fields[name], [block, name], "m or s", positive=False)
    return cls(**kwargs)


def load_job(path: str | os.PathLike[str]) -> Job:
    """Read, validate and convert a paint job file.

    Args:
        path: the YAML job; a mesh or URDF named in it is relative to this file.

    Returns:
        The job, in SI units.

    Raises:
        ScenarioError: a field is missing, unknown, of the wrong type or out of range (the
            mesh does not load, faces no painter, the fan is wider than the part, ...).
        RobotError: the robot cannot be loaded.
    """
    source = Path(path)
    data, node = read_document(source, "job")
    rd = Reader(node)
    if not isinstance(data, dict):
        raise rd.fail([], data, f"the top level of {source} must be a mapping of fields")
    rd.check_duplicate_keys(node, [])
    top = rd.mapping(data, [], _TOP_REQUIRED, _TOP_OPTIONAL)
    base = relative_base(source)  # the current directory for a job read from a stream
    robot, (seed_q, home_q) = read_robot_and_positions(rd, top, base, ("seed_q", "home_q"))
    limits = read_limits(rd, top["limits"], robot)
    sample_time, output_dt = read_timing(rd, top)
    part, surfaces = _read_parts(rd, top["part"], base)
    raster = _read_raster(rd, top.get("raster"))
    spec = _read_spec(rd, top.get("spec"))
    cell = _read_cell(rd, top.get("cell"), base)
    controller = None
    if "controller" in top:
        controller = read_controller(rd, top["controller"], robot.joint_names)
    brush, spray, raster, layout, paint_speed, flow_given, target_um = _read_brush(
        rd, top["brush"], limits, spec, part, raster
    )
    gun = _read_settings(rd, top.get("gun"), GunTiming, "gun", ("on_delay", "off_delay", "extend"))
    if spec is not None and (top.get("gun") or {}).get("extend") is None:
        # paint past the outline along the strokes, as far as the outline's film needs
        extend = min(edge_extension(spray, spec.tolerance), raster.overspray)
        gun = dataclasses.replace(gun, extend=extend)
        # and as far again as each stroke's fan still meets the part: its run-on that much
        # longer (a round or slanted outline)
        raster = dataclasses.replace(raster, reach=True)
        if surfaces is not None:
            surfaces = dataclasses.replace(
                surfaces,
                rasters=tuple(
                    None if r is None else dataclasses.replace(r, reach=True)
                    for r in surfaces.rasters
                ),
            )
    elif gun.extend > raster.overspray:
        raise rd.fail(
            ["gun", "extend"],
            gun.extend,
            f"must be at most raster.overspray ({raster.overspray:g} m): the gun paints "
            "only on the strokes' run-on",
        )
    approach = _read_settings(
        rd, top.get("approach"), Approach, "approach", ("clearance", "lead_in", "blend_radius")
    )
    film = _read_settings(rd, top.get("film"), FilmGrid, "film", ("spacing", "margin"))
    if not (math.isfinite(film.spacing) and film.spacing > 0):
        raise rd.fail(["film", "spacing"], film.spacing, "must be > 0 [m]")
    # the timing checks want a path length: the shortest stroke is a safe stand-in
    check_timing(rd, brush.fan_width, paint_speed, sample_time, output_dt)
    job = Job(
        name=source.stem,
        source=source,
        robot=robot,
        part=part,
        brush=brush,
        spray=spray,
        raster=raster,
        gun=gun,
        approach=approach,
        limits=limits,
        settings=PlannerSettings(sample_time=sample_time, output_dt=output_dt),
        seed_q=seed_q,
        home_q=home_q,
        film=film,
        spec=spec,
        layout=layout,
        paint_speed=paint_speed,
        flow_given=flow_given,
        target_thickness_um=target_um,
        coverage=_read_coverage(rd, top["part"]),
        cell=cell,
        surfaces=surfaces,
        controller=controller,
    )
    # a mesh whose path would be too long is refused now; the strokes themselves are laid by
    # the pipeline's first stage (a fan wider than the part, a sliver-only mesh or a
    # direction along the normal is refused there, before any planning)
    _check_size(job)
    return job
