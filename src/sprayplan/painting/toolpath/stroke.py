"""A stroke, and where parallel strokes lie across a part: the pieces every stroke planner shares.

:class:`Stroke` is one pass of the gun (TCP points, gun orientations, where paint starts and
stops along it); :func:`stroke_offsets` places the strokes' centre lines across the part (the
fans covering it, ``pitch`` apart, or the outer ones at ``raster.edge_offset``).

May import: :mod:`sprayplan.painting.settings` and the rooms below painting.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from ...errors import PathError, ScenarioError
from ..settings import Brush, Raster

__all__ = ["Stroke", "stroke_offsets"]

_COUNT_TOL = 1e-9  # slack in ceil() of the stroke count, against rounding


def _frozen(a: object) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _orientation(d: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(3, 3) TCP rotation matrix: columns ``x = d x n``, ``y = -d``, ``z = -n``."""
    return np.column_stack([np.cross(d, normal), -d, -normal])


@dataclass(frozen=True, eq=False)
class Stroke:
    """One straight or curved pass of the gun, with its overspray run-in and run-out.

    Attributes:
        points: (k, 3) TCP positions along the stroke, in the order travelled [m].
        rotations: the k TCP orientations (one scipy ``Rotation``).
        paint_start: arc length along the stroke where the gun comes over the part [m].
        paint_end: arc length where it leaves the part [m]; the gun is on in between.
        slant: ``(start, end)``: how slanted the part's outline is where the stroke crosses it,
            ``|tan|`` of its angle to the across direction (0: square to the stroke, as on a
            panel).
        reach: ``(start, end)``: how far past ``paint_start`` (before it) and past
            ``paint_end`` along the stroke its fan band still meets the part [m]: 0 where the
            outline is square to the stroke, more where the outline is slanted or round (the
            fan's edge leaves the part after its centre line does); a film spec paints that much
            further past the outline (:func:`~sprayplan.painting.motion.program.paint_past`).
        edges: ``(start, end)``: arc lengths where the stroke's own poses (the part's
            surface) begin and end, its run-in before and its run-out after [m]; the raster
            turns the gun from there (:func:`~.raster.join_strokes`). ``None``: the paint
            span's ends (a panel's, where they are the same).
        length: arc length of the stroke, the chord length of ``points`` [m] (computed).
    """

    points: np.ndarray
    rotations: Rotation
    paint_start: float
    paint_end: float
    slant: tuple[float, float] = (0.0, 0.0)
    reach: tuple[float, float] = (0.0, 0.0)
    edges: tuple[float, float] | None = None
    length: float = field(init=False)

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
            raise PathError(f"a stroke needs (k >= 2, 3) points, got shape {points.shape}")
        if len(self.rotations) != len(points) or self.rotations.single:
            raise PathError(f"a stroke needs one rotation per point: {len(points)} points")
        chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
        if np.any(chords <= 1e-12):
            raise PathError("a stroke has two equal consecutive points")
        length = float(chords.sum())
        start, end = float(self.paint_start), float(self.paint_end)
        if not -1e-9 <= start <= end <= length + 1e-9:
            raise PathError(
                f"paint span [{start:.6g}, {end:.6g}] m is not within the stroke "
                f"[0, {length:.6g}] m"
            )
        object.__setattr__(self, "points", _frozen(points))
        object.__setattr__(self, "paint_start", min(max(start, 0.0), length))
        object.__setattr__(self, "paint_end", min(max(end, 0.0), length))
        object.__setattr__(self, "length", length)
        if self.edges is not None:
            e0, e1 = (min(max(float(e), 0.0), length) for e in self.edges)
            if not e0 <= e1:
                raise PathError(f"stroke edges [{e0:.6g}, {e1:.6g}] m are not in order")
            object.__setattr__(self, "edges", (e0, e1))

    @property
    def turn_edges(self) -> tuple[float, float]:
        """:attr:`edges`, or the paint span's ends when they are not given [m]."""
        return self.edges if self.edges is not None else (self.paint_start, self.paint_end)

    @property
    def s(self) -> np.ndarray:
        """(k,) arc length of each point from the start of the stroke [m]."""
        chords = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(chords)])

    def reversed(self) -> Stroke:
        """The same stroke travelled the other way (same orientations, no wrist flip)."""
        return Stroke(
            points=self.points[::-1],
            rotations=self.rotations[::-1],
            paint_start=self.length - self.paint_end,
            paint_end=self.length - self.paint_start,
            slant=(self.slant[1], self.slant[0]),
            reach=(self.reach[1], self.reach[0]),
            edges=None
            if self.edges is None
            else (self.length - self.edges[1], self.length - self.edges[0]),
        )


def _count(extent: float, brush: Brush) -> int:
    """Number of strokes whose fans cover ``extent``; error if the fan is wider."""
    if brush.fan_width > extent + 1e-12:
        raise ScenarioError(
            "brush.fan_width",
            brush.fan_width,
            f"the fan ({brush.fan_width:g} m) is wider than the part across the strokes "
            f"({extent:.6g} m); use a narrower fan or another raster.direction",
        )
    return int(np.ceil(max(extent - brush.fan_width, 0.0) / brush.pitch - _COUNT_TOL)) + 1


def _offsets(n: int, pitch: float) -> np.ndarray:
    """Stroke offsets across the part from its middle, first at the negative side."""
    return (np.arange(n) - 0.5 * (n - 1)) * pitch


def stroke_offsets(extent: float, brush: Brush, raster: Raster) -> np.ndarray:
    """Offsets of the stroke centre lines across the part from its middle [m], (n,).

    The first is on the negative side of ``across``. Without ``raster.edge_offset``, the
    fewest strokes ``brush.pitch`` apart whose fans cover ``extent``, centred (the module
    docstring); with it, the outermost centres lie ``edge_offset`` beyond each edge
    (inside where negative) and the fewest strokes no more than ``brush.pitch`` apart lie
    evenly between them (the layout :func:`sprayplan.painting.toolpath.pitch.place_strokes`
    plans for a film spec).

    Args:
        extent: the part's extent across the strokes [m].
        brush: fan width and pitch.
        raster: the layout (``edge_offset``).

    Raises:
        ScenarioError: the fan is wider than the part (without ``edge_offset``), or the
            ``edge_offset`` leaves no room for a stroke.
    """
    if raster.edge_offset is None:
        return _offsets(_count(extent, brush), brush.pitch)
    span = extent + 2.0 * raster.edge_offset
    if span < 0.0:
        raise ScenarioError(
            "raster.edge_offset",
            raster.edge_offset,
            f"puts the outer strokes past each other on a part {extent:.6g} m across",
        )
    n = int(np.ceil(span / brush.pitch - _COUNT_TOL)) + 1
    return np.linspace(-0.5 * span, 0.5 * span, n) if n > 1 else np.zeros(1)
