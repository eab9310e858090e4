"""The tool path of a job: the raster direction chosen by planning, and its coverage.

The pieces of the direction loop, which :func:`.paint.paint` runs (the loop is in the
pipeline, the program stage is called from there, never from here):

* :func:`to_try`: with ``raster.direction: auto`` (the default for a mesh), the candidate
  directions (horizontal, vertical and the principal axes of the painted faces in their
  plane); an explicit direction first, then the others (planned only when it fails, to name
  the one that works);
* :func:`try_raster`: one candidate's strokes laid and the whole program planned over them
  (by the planner it is given), its outcome in words;
* :func:`choose`: the feasible candidates (every limit holds), the fastest (shortest cycle)
  among those that reach the coverage; every candidate's outcome is kept, so the summary
  says why the others fell.
* :func:`raster_coverage`: the share of the part's area that some gun-on fan footprint
  reaches (the fan's segment, ``fan_width`` across, at the aim point ``standoff`` along the
  gun axis), from the planned path, with where the largest bare area is.
  :func:`check_coverage` refuses (exit 3) a program below ``part.coverage``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import AcceptanceError, IKError, PlanningError, ScenarioError, SprayPlanError
from .motion.program import Program
from .part.kinds import MeshPart, Panel
from .settings import Brush, Direction, Raster
from .toolpath.raster import RasterPath, lay_raster
from .toolpath.strokes import Assembly

__all__ = [
    "Coverage",
    "Candidate",
    "ToolPath",
    "raster_coverage",
    "candidate_rasters",
    "PlansPrograms",
    "to_try",
    "try_raster",
    "choose",
    "check_coverage",
]

_COVERAGE_SPACING = 0.01  # m: surface points the coverage is counted on
#: The variance ratio along a mesh's principal axes below which it counts as round.
_ELONGATED = 1.1
_SAME_DIRECTION_DEG = 10.0  # a principal axis this close to a named direction is that one


@dataclass(frozen=True, eq=False)
class Coverage:
    """How much of the part the gun-on fans reach.

    Attributes:
        share: reached area over the part's area [-].
        area: the part's area counted [m²].
        bare_area: area no gun-on fan reaches [m²].
        bare_center: (3,) centroid of the largest connected bare area [m], or ``None``.
        bare_largest: area of that largest bare piece [m²].
    """

    share: float
    area: float
    bare_area: float
    bare_center: np.ndarray | None
    bare_largest: float

    def where(self) -> str:
        """Where the largest bare area is, in words."""
        if self.bare_center is None:
            return "nothing bare"
        x, y, z = self.bare_center
        return (
            f"{self.bare_area:.4f} m^2 bare, the largest piece {self.bare_largest:.4f} m^2 "
            f"around ({x:.3f}, {y:.3f}, {z:.3f}) m"
        )


def raster_coverage(
    part: Panel | MeshPart, raster: RasterPath, brush: Brush, spacing: float = _COVERAGE_SPACING
) -> Coverage:
    """The share of ``part`` some gun-on fan footprint of ``raster`` reaches.

    A surface point (``part.surface_grid(spacing)``) is reached when, for the nearest
    gun-on path point of some stroke, it lies within half the fan width along the fan
    axis, within one path step along the stroke and within a fan width along the gun axis
    of the aim point (``standoff`` along the gun axis from the TCP).
    """
    grid = part.surface_grid(spacing)
    pts = grid.points
    on = raster.gun_on(raster.arc_length) & (raster.stroke > 0)
    mats = raster.rotations.as_matrix()
    aim = raster.positions + brush.standoff * mats[:, :, 2]
    step = float(np.max(np.diff(raster.arc_length)))
    reached = np.zeros(len(pts), dtype=bool)
    for k in np.unique(raster.stroke[on]):
        idx = np.flatnonzero(on & (raster.stroke == k))
        _, near = cKDTree(aim[idx]).query(pts, workers=-1)
        j = idx[near]
        rel = pts - aim[j]
        across = np.abs(np.einsum("ij,ij->i", rel, mats[j, :, 0]))
        along = np.abs(np.einsum("ij,ij->i", rel, mats[j, :, 1]))
        depth = np.abs(np.einsum("ij,ij->i", rel, mats[j, :, 2]))
        reached |= (across <= 0.5 * brush.fan_width) & (along <= step) & (depth <= brush.fan_width)
    w = grid.weights
    bare = ~reached
    center, largest = None, 0.0
    if bare.any():
        b = np.flatnonzero(bare)
        pairs = cKDTree(pts[b]).query_pairs(1.5 * spacing, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), (len(b), len(b)))
        _, label = connected_components(graph, directed=False)
        areas = np.bincount(label, weights=w[b])
        big = int(np.argmax(areas))
        sel = b[label == big]
        center = (w[sel] @ pts[sel]) / w[sel].sum()
        largest = float(areas[big])
    return Coverage(
        share=float(w[reached].sum() / w.sum()),
        area=float(w.sum()),
        bare_area=float(w[bare].sum()),
        bare_center=center,
        bare_largest=largest,
    )


@dataclass(frozen=True, eq=False)
class Candidate:
    """One raster direction tried.

    Attributes:
        name: ``horizontal``, ``vertical`` or ``axis [x, y, z]``.
        raster: the raster settings.
        path: the strokes joined, or ``None`` when none could be laid.
        program: the planned program, or ``None`` when it could not be planned.
        coverage: its coverage, or ``None``.
        outcome: in words: the cycle time, or why it fell.
        error: the error that felled it, or ``None``.
    """

    name: str
    raster: Raster
    path: RasterPath | None
    program: Program | None
    coverage: Coverage | None
    outcome: str
    error: SprayPlanError | None = None


@dataclass(frozen=True, eq=False)
class ToolPath:
    """The chosen raster and its program.

    Attributes:
        chosen: the candidate planned.
        tried: every candidate tried, the chosen one among them.
        auto: whether the direction was chosen (``raster.direction: auto``).
        required: ``part.coverage``.
    """

    chosen: Candidate
    tried: tuple[Candidate, ...]
    auto: bool
    required: float

    @property
    def program(self) -> Program:
        """The chosen program."""
        assert self.chosen.program is not None  # a ToolPath holds a planned candidate
        return self.chosen.program

    @property
    def path(self) -> RasterPath:
        """The chosen strokes, joined."""
        assert self.chosen.path is not None
        return self.chosen.path

    @property
    def coverage(self) -> Coverage:
        """The chosen program's coverage."""
        assert self.chosen.coverage is not None
        return self.chosen.coverage

    def table(self) -> str:
        """The direction, coverage and the candidates' outcomes, as plain text."""
        how = "chosen by planning" if self.auto else "as the job says"
        lines = [
            f"raster direction {self.chosen.name} ({how})",
            f"coverage [%]                         {100 * self.coverage.share:.1f}"
            f" (part.coverage {100 * self.required:.0f}; {self.coverage.where()})",
        ]
        if len(self.tried) > 1:
            lines += [f"  {c.name}: {c.outcome}" for c in self.tried]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, object]:
        """The ``--json`` keys: ``direction``, ``coverage``, ``directions_tried``."""
        return {
            "direction": self.chosen.name,
            "coverage": self.coverage.share,
            "directions_tried": {c.name: c.outcome for c in self.tried},
        }


def _name(direction: object) -> str:
    if isinstance(direction, Direction):
        return direction.value
    return "axis [" + ", ".join(f"{x:.3f}" for x in np.asarray(direction)) + "]"


def candidate_rasters(part: Panel | MeshPart, raster: Raster) -> list[Raster]:
    """The rasters ``auto`` tries: horizontal, vertical, the principal axes (meshes).

    For a panel, ``auto`` is horizontal (its edges are the principal axes). For a mesh, the
    principal axes of the painted vertices in the principal plane are added unless within
    10 deg of horizontal or vertical, or the part is round (the vertices' variances along
    the two axes within :data:`_ELONGATED` of each other: the axes are then rounding's).
    """
    named = [Direction.HORIZONTAL, Direction.VERTICAL]
    axes = part.principal_axes()
    if axes is None:  # a panel: its edges are its principal axes
        return [dataclasses.replace(raster, direction=Direction.HORIZONTAL)]
    out = [dataclasses.replace(raster, direction=d) for d in named]
    spread, vecs = axes
    if spread[1] < _ELONGATED * spread[0]:
        return out  # a round part (a dome, a disc): its principal axes are noise
    for a, b in vecs.T:
        axis = a * part.right + b * part.up
        tilt = np.degrees(np.arctan2(abs(b), abs(a)))  # from horizontal
        if min(tilt, 90.0 - tilt) > _SAME_DIRECTION_DEG:
            out.append(dataclasses.replace(raster, direction=tuple(axis)))
    return out


class PlansPrograms(Protocol):
    """The program stage, as :func:`try_raster` calls it: ``planner(job, raster_path)``."""

    def __call__(self, job, raster: RasterPath) -> Program:
        """The whole program of ``job`` over ``raster`` (limits checked, in its cell)."""
        ...


def to_try(part: Panel | MeshPart | Assembly, raster: Raster) -> list[Raster]:
    """The rasters to plan, in order: ``auto``'s candidates, or the job's direction first.

    An explicit direction is followed by the other candidates, planned only when it fails
    (to say which direction would plan instead).
    """
    whole = part.whole
    if raster.direction is Direction.AUTO:
        return candidate_rasters(whole, raster)
    name = _name(raster.direction)
    return [raster] + [r for r in candidate_rasters(whole, raster) if _name(r.direction) != name]


def try_raster(
    part: Panel | MeshPart | Assembly,
    brush: Brush,
    raster: Raster,
    planner: PlansPrograms,
    job,
) -> Candidate:
    """Lay the strokes for ``raster`` and plan the program over them: one :class:`Candidate`.

    A failure is the candidate's outcome, not an exception.
    """
    name = _name(raster.direction)
    note = ""
    try:
        path = lay_raster(part, brush, raster)
    except SprayPlanError as exc:
        return Candidate(name, raster, None, None, None, f"no strokes: {exc}", exc)
    try:
        program = planner(job, path)
    except (IKError, PlanningError) as exc:
        # the turn rate continued off the part turns the gun further on a long stretch (a
        # spec's run-on): where that leaves reach or a limit, the rate faded within the run-ons
        faded = lay_raster(part, brush, raster, continue_turn_rate=False)
        if np.array_equal(faded.rotations.as_quat(), path.rotations.as_quat()):
            return Candidate(name, raster, path, None, None, f"refused: {exc}", exc)  # a panel
        try:
            program = planner(job, faded)
        except SprayPlanError:
            return Candidate(name, raster, path, None, None, f"refused: {exc}", exc)
        path, note = faded, " (the turn rate faded within the run-ons)"
    except SprayPlanError as exc:
        return Candidate(name, raster, path, None, None, f"refused: {exc}", exc)
    coverage = raster_coverage(part.whole, path, brush)
    violation = program.violation()
    sm = program.summary()
    outcome = (
        f"cycle {sm.cycle_time:.2f} s, {100 * sm.gun_on_at_speed:.1f} % at speed, "
        f"coverage {100 * coverage.share:.1f} %{note}"
    )
    if violation is not None:
        outcome = f"breaks a limit: {violation}"
    return Candidate(name, raster, path, program, coverage, outcome)


def choose(tried: Sequence[Candidate], auto: bool, required: float) -> ToolPath:
    """The tool path among the candidates tried (in :func:`to_try`'s order).

    Args:
        tried: the candidates planned; for an explicit direction, its own first.
        auto: whether the direction is chosen (``raster.direction: auto``).
        required: ``part.coverage``, the share a candidate must reach to be preferred.

    Returns:
        An explicit direction's candidate when it planned; else, for ``auto``, the one that
        reaches ``required`` in the shortest cycle (the shortest if none reaches it).

    Raises:
        SprayPlanError: no candidate can be planned (the first one's error, the others'
            outcomes added); an explicit direction that cannot be planned (its error, and
            the direction that works when one does, as ``raster.direction``).
    """
    first = tried[0]
    if not auto:
        if first.program is not None:
            return ToolPath(first, (first,), False, required)
        works = [c for c in tried[1:] if c.program is not None and c.program.violation() is None]
        if not works:
            assert first.error is not None
            raise first.error
        hint = "; ".join(f"{c.name}: {c.outcome}" for c in works)
        raise ScenarioError(
            "raster.direction",
            first.name,
            f"{first.outcome}; raster.direction {works[0].name} plans ({hint})",
        ) from first.error
    ok = [c for c in tried if c.program is not None and c.program.violation() is None]
    if not ok and len(tried) == 1 and tried[0].error is not None:
        raise tried[0].error
    if not ok:
        raise ScenarioError(
            "raster.direction",
            "auto",
            "no raster direction can be planned: "
            + "; ".join(f"{c.name}: {c.outcome}" for c in tried),
        )

    def key(c: Candidate) -> tuple:
        assert c.program is not None and c.coverage is not None
        return (c.coverage.share < required, c.program.summary().cycle_time)

    best = min(ok, key=key)
    return ToolPath(best, tuple(tried), True, required)


def check_coverage(tool_path: ToolPath) -> None:
    """Refuse a program whose fans reach less than ``part.coverage`` of the part.

    Raises:
        AcceptanceError: (criterion ``coverage``, exit 3) naming where the bare area is.
    """
    cov = tool_path.coverage
    if cov.share >= tool_path.required:
        return
    raise AcceptanceError(
        "coverage",
        cov.share,
        tool_path.required,
        f"the gun-on fans reach {100 * cov.share:.1f} % of the part's {cov.area:.3f} m^2, "
        f"below part.coverage {100 * tool_path.required:.0f} %: {cov.where()}",
    )
