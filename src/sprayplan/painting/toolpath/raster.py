"""The raster: strokes joined by U-turns into one dense, continuous pose sequence.

Turns (:func:`join_strokes`): beyond the overspray, each pair of strokes is joined by a
straight run-out of the shorter end (so that both ends line up), then a quintic Hermite U-turn
with end tangents of length ``2.4 g`` (``g`` = distance between the lined-up ends, the pitch
on a panel) and zero second derivatives: tangent- and curvature-continuous with the strokes
(curvature 0 at both ends), peak curvature ``2.20 / g`` (a half circle would have ``2 / g``
with a jump from 0), reaching ``0.75 g`` beyond the stroke ends. The gun is off there.

The gun's pose from where one stroke leaves the part's surface to where the next one comes
back over it (run-out, turn, run-in) is a quintic in the rotation vector that takes over the
strokes' turn rates and their derivatives at both ends (:func:`_off_paint_rotations`): on a
curved part the rate the gun turns at along a stroke changes over that whole stretch, not
within each run-on.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.spatial.transform import Rotation, RotationSpline, Slerp

from ...errors import PathError
from ..settings import Brush, Direction
from .strokes import _COUNT_TOL, Stroke, _frozen, part_strokes

__all__ = ["RasterPath", "join_strokes", "lay_raster", "smoothstep", "TURN_TANGENT"]

#: Length of the U-turn's end tangents, in units of the gap between the strokes (minimises
#: the peak curvature of the quintic, to 2.20 / gap).
TURN_TANGENT = 2.4
_TURN_TABLE = 1024  # arc-length table points of a turn's quintic


@dataclass(frozen=True, eq=False)
class RasterPath:
    """Strokes and turns joined into one dense, continuous pose sequence.

    Attributes:
        positions: (N, 3) TCP positions [m], at most ``step`` apart.
        rotations: the N TCP orientations (one scipy ``Rotation``).
        stroke: (N,) int: the stroke number (1 for the first) on stroke points, 0 on turns.
        paint_spans: (n_strokes, 2) arc lengths along the whole path where the gun is over
            the part, stroke by stroke [m] (``[paint_start, paint_end]``).
        arc_length: (N,) cumulative chord length of ``positions`` from the start [m].
        brush: the brush the strokes were made for.
        slants: (n_strokes, 2) the outline's slant where each stroke crosses it, at its paint
            start and end (:attr:`~.strokes.Stroke.slant`); zeros if not given.
        run_on: (n_strokes, 2) the run-in before each paint span and the run-out after it
            [m] (how far the gun may paint past the outline); zeros if not given.
        reaches: (n_strokes, 2) how far before each paint span and after it the stroke's fan
            band still meets the part (:attr:`~.strokes.Stroke.reach`) [m]; zeros if not
            given.
    """

    positions: np.ndarray
    rotations: Rotation
    stroke: np.ndarray
    paint_spans: np.ndarray
    arc_length: np.ndarray
    brush: Brush
    slants: np.ndarray | None = None
    run_on: np.ndarray | None = None
    reaches: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "positions", _frozen(self.positions))
        stroke = np.array(self.stroke, dtype=int)
        stroke.setflags(write=False)
        object.__setattr__(self, "stroke", stroke)
        object.__setattr__(self, "paint_spans", _frozen(self.paint_spans))
        object.__setattr__(self, "arc_length", _frozen(self.arc_length))
        n_strokes = len(self.paint_spans)
        for name in ("slants", "run_on", "reaches"):
            value = getattr(self, name)
            object.__setattr__(
                self, name, _frozen(np.zeros((n_strokes, 2)) if value is None else value)
            )
        n = len(self.positions)
        if not (len(self.rotations) == len(self.stroke) == len(self.arc_length) == n):
            raise PathError("positions, rotations, stroke and arc_length differ in length")

    def __len__(self) -> int:
        return len(self.positions)

    @property
    def n_strokes(self) -> int:
        """Number of strokes."""
        return len(self.paint_spans)

    @property
    def length(self) -> float:
        """Length of the whole path [m]."""
        return float(self.arc_length[-1])

    def gun_on(self, s: np.ndarray | float) -> np.ndarray:
        """Whether the gun is on (over the part) at arc length(s) ``s`` [m]."""
        s = np.asarray(s, dtype=float)
        on = (s[..., None] >= self.paint_spans[:, 0]) & (s[..., None] <= self.paint_spans[:, 1])
        return on.any(axis=-1)


def _dense_stroke(stroke: Stroke, step: float) -> tuple[np.ndarray, Rotation]:
    """The stroke at equal chord-parameter steps <= ``step``.

    A cubic spline through its points (exactly the line for a straight stroke), a rotation
    spline through its poses.
    """
    s = stroke.s
    n = max(1, int(np.ceil(stroke.length / step - _COUNT_TOL)))
    u = np.linspace(0.0, stroke.length, n + 1)
    k = min(3, len(s) - 1)
    positions = make_interp_spline(s, stroke.points, k=k)(u)
    positions[0], positions[-1] = stroke.points[0], stroke.points[-1]
    return positions, RotationSpline(s, stroke.rotations)(u)


def _hermite(t: np.ndarray, p0, m0, m1, p1) -> np.ndarray:
    """Quintic Hermite curve with end tangents ``m0``, ``m1`` and zero second derivatives."""
    t = t[:, None]
    t3, t4, t5 = t**3, t**4, t**5
    h5 = 10 * t3 - 15 * t4 + 6 * t5
    return (
        (1 - h5) * p0
        + (t - 6 * t3 + 8 * t4 - 3 * t5) * m0
        + (-4 * t3 + 7 * t4 - 3 * t5) * m1
        + h5 * p1
    )


def smoothstep(x: np.ndarray) -> np.ndarray:
    """``10 x^3 - 15 x^4 + 6 x^5`` of ``x`` clipped to [0, 1]: C2, flat at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return 10 * x**3 - 15 * x**4 + 6 * x**5


def _hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _inverse_right_jacobian(phi: np.ndarray) -> np.ndarray:
    """``J_r(phi)^-1`` of SO(3): a body rate ``w`` of ``R exp(phi)`` is ``phi' = J_r^-1 w``."""
    angle = float(np.linalg.norm(phi))
    K = _hat(phi)
    if angle < 1e-6:
        return np.eye(3) + 0.5 * K + K @ K / 12.0
    c = 1.0 / angle**2 - (1.0 + np.cos(angle)) / (2.0 * angle * np.sin(angle))
    return np.eye(3) + 0.5 * K + c * (K @ K)


def _off_paint_rotations(
    a: Stroke, b: Stroke, x: np.ndarray, y: np.ndarray, length: float
) -> Rotation:
    """The gun's poses from the end of ``a``'s surface to the start of ``b``'s.

    ``x`` (k,) in [0, 1] is the share of the ``length`` [m] from one to the other along the
    raster (run-out, turn, run-in), from :attr:`~.strokes.Stroke.turn_edges` of ``a`` to
    those of ``b``; ``y`` (k,) the share of the turn proper (between the two strokes' last
    and first points; clipped to [0, 1]). ``R = R_a exp(theta)``, ``R_a`` the pose of ``a``
    where its surface ends, ``theta`` the rotation vector: the quintic Hermite terms in
    ``x`` that take over the strokes' body-frame turn rates ``w`` [rad/m] and their
    derivatives at both ends (zero at the other end), plus ``log(R_a^-1 R_b)`` (``R_b``:
    the pose of ``b`` where its surface starts) with the smoothstep in ``y``, so the change
    of pose from one stroke to the next stays within the turn, where it was, and the pose,
    the turn rate and its derivative are continuous where the gun leaves the part and
    comes back. On a cylinder painted along its curvature the gun turns at ``w = 1 / R``
    along each stroke and the next stroke turns it back: the rate now reverses over the
    whole stretch, a peak change of ``3 w / length`` (R 0.6 m, ``w`` 1.45 rad/m, 0.45 m
    off the part: 10 rad/m^2) where it used to fade to zero within each run-on and start
    again (``1.5 w / overspray``: 22 rad/m^2 at 0.1 m), which held joint 6 at its
    acceleration limit (540 deg/s^2) and slowed the gun
    down before the part's edge (the horizontal cylinder: 94.6 % of the gun-on length at
    speed, now 98.7 %). Without turn rates (a panel) this is the smoothstep slerp from
    ``R_a`` to ``R_b`` within the turn.
    """
    spline_a = RotationSpline(a.s, a.rotations)
    spline_b = RotationSpline(b.s, b.rotations)
    end_a, start_b = a.turn_edges[1], b.turn_edges[0]
    r_a, r_b = spline_a(end_a), spline_b(start_b)
    w_a, dw_a = (np.asarray(spline_a(end_a, k)) for k in (1, 2))
    w_b, dw_b = (np.asarray(spline_b(start_b, k)) for k in (1, 2))
    delta = (r_a.inv() * r_b).as_rotvec()
    inv = _inverse_right_jacobian(delta)
    t = np.asarray(x, dtype=float)[:, None]
    t3, t4, t5 = t**3, t**4, t**5
    theta = (
        (t - 6 * t3 + 8 * t4 - 3 * t5) * (length * w_a)
        + (0.5 * t**2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5) * (length**2 * dw_a)
        + smoothstep(np.asarray(y, dtype=float))[:, None] * delta
        + (-4 * t3 + 7 * t4 - 3 * t5) * (length * (inv @ w_b))
        + (0.5 * t3 - t4 + 0.5 * t5) * (length**2 * (inv @ dw_b))
    )
    return r_a * Rotation.from_rotvec(theta)


def _turn(a: Stroke, b: Stroke, step: float, index: int) -> tuple[np.ndarray, Rotation]:
    """Interior points and poses of the turn from the end of ``a`` to the start of ``b``."""
    p0, p1 = a.points[-1], b.points[0]
    t0 = p0 - a.points[-2]
    t1 = b.points[1] - p1
    t0, t1 = t0 / np.linalg.norm(t0), t1 / np.linalg.norm(t1)
    cos = float(t0 @ t1)
    e = float((p1 - p0) @ t0)
    run_out = lead_in = 0.0
    if cos < 0.0:  # a U-turn: line the two ends up first
        if e > 0.0:
            run_out = e
        else:
            lead_in = e / cos
    q0, q1 = p0 + run_out * t0, p1 - lead_in * t1
    gap = float(np.linalg.norm(q1 - q0))
    if gap < 1e-6:
        raise PathError(f"strokes {index + 1} and {index + 2} end and start at the same point")
    m = (TURN_TANGENT if cos < 0.0 else 1.0) * gap
    table_t = np.linspace(0.0, 1.0, _TURN_TABLE + 1)
    curve = _hermite(table_t, q0, m * t0, m * t1, q1)
    table_s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
    total = run_out + table_s[-1] + lead_in
    n = max(2, int(np.ceil(total / step - _COUNT_TOL)))
    s = np.linspace(0.0, total, n + 1)[1:-1]
    points = np.empty((len(s), 3))
    first = s < run_out
    last = s > run_out + table_s[-1]
    mid = ~first & ~last
    points[first] = p0 + s[first, None] * t0
    points[last] = p1 - (total - s[last])[:, None] * t1
    t_mid = np.interp(s[mid] - run_out, table_s, table_t)
    points[mid] = _hermite(t_mid, q0, m * t0, m * t1, q1)
    x = s / total
    weight = smoothstep(x)  # orientation: C2 smoothstep slerp
    ends = Rotation.concatenate([a.rotations[-1], b.rotations[0]])
    return points, Slerp([0.0, 1.0], ends)(weight)


def join_strokes(
    strokes: tuple[Stroke, ...] | list[Stroke],
    brush: Brush,
    step: float = 0.002,
    *,
    continue_turn_rate: bool = True,
) -> RasterPath:
    """Join strokes by smooth U-turns into one dense pose sequence.

    Each stroke is sampled at equal steps of at most ``step`` along it (a cubic spline through
    its points with the chord-length parameter, so a straight stroke stays exactly
    straight); consecutive strokes are joined by the turn of the module docstring, sampled
    at the same steps. From the surface's end on one stroke to its start on the next the
    orientation is :func:`_off_paint_rotations`' (on a panel, a quintic smoothstep slerp
    between the two strokes' orientations within the turn). A cubic spline
    through the result (chord-length parameter) stays within micrometres of the straight
    strokes wherever the gun is on.

    Args:
        strokes: the strokes, in the order painted (as :func:`panel_strokes` returns them).
        brush: the brush they were made for (kept in the result for the film model).
        step: largest distance between consecutive points [m].
        continue_turn_rate: off the part, the orientation of :func:`_off_paint_rotations`;
            ``False``: the strokes' own run-on orientations (the turn rate fading to zero
            within each run-on) and the smoothstep slerp within the turn, which turn the gun
            less on a long stretch off the part (the fallback of
            :func:`~.toolpath.plan_tool_path` where the continued rate leaves reach).

    Returns:
        The raster path.

    Raises:
        PathError: no strokes, ``step`` <= 0, or two strokes that meet end to start.
    """
    strokes = tuple(strokes)
    if not strokes:
        raise PathError("no strokes to join")
    if not (isinstance(step, (int, float)) and step > 0.0 and np.isfinite(step)):
        raise PathError(f"step must be > 0 [m], got {step!r}")
    positions, rotations, labels, bounds = [], [], [], []
    n_points = 0
    for i, stroke in enumerate(strokes):
        pts, rot = _dense_stroke(stroke, step)
        bounds.append((n_points, n_points + len(pts) - 1))
        positions.append(pts)
        rotations.append(rot)
        labels.append(np.full(len(pts), i + 1))
        n_points += len(pts)
        if i + 1 < len(strokes):
            t_pts, t_rot = _turn(stroke, strokes[i + 1], step, i)
            positions.append(t_pts)
            rotations.append(t_rot)
            labels.append(np.zeros(len(t_pts), dtype=int))
            n_points += len(t_pts)
    all_positions = np.concatenate(positions)
    chords = np.linalg.norm(np.diff(all_positions, axis=0), axis=1)
    if np.any(chords <= 1e-12):
        raise PathError("the joined path has two equal consecutive points")
    arc = np.concatenate([[0.0], np.cumsum(chords)])
    spans, run_on, reaches = [], [], []
    # each stroke's arc length along the raster over its own: 1 but for rounding on curves
    scales = [
        (arc[last] - arc[first]) / stroke.length
        for stroke, (first, last) in zip(strokes, bounds, strict=True)
    ]
    for stroke, (first, _), scale in zip(strokes, bounds, scales, strict=True):
        spans.append(
            [arc[first] + stroke.paint_start * scale, arc[first] + stroke.paint_end * scale]
        )
        run_on.append([stroke.paint_start * scale, (stroke.length - stroke.paint_end) * scale])
        reaches.append([stroke.reach[0] * scale, stroke.reach[1] * scale])
    quats = Rotation.concatenate(rotations).as_quat()
    for i in range(len(strokes) - 1 if continue_turn_rate else 0):  # off the part
        (first_a, last_a), (first_b, _) = bounds[i], bounds[i + 1]
        end = arc[first_a] + strokes[i].turn_edges[1] * scales[i]
        start = arc[first_b] + strokes[i + 1].turn_edges[0] * scales[i + 1]
        off = np.flatnonzero((arc > end) & (arc < start))
        if start > end and len(off):
            x = (arc[off] - end) / (start - end)
            turn0, turn1 = arc[last_a], arc[first_b]  # the turn proper
            y = (arc[off] - turn0) / (turn1 - turn0)
            rot = _off_paint_rotations(strokes[i], strokes[i + 1], x, y, start - end)
            quats[off] = rot.as_quat()
    return RasterPath(
        positions=all_positions,
        rotations=Rotation.from_quat(quats),
        stroke=np.concatenate(labels),
        paint_spans=np.array(spans),
        arc_length=arc,
        brush=brush,
        slants=np.array([s.slant for s in strokes], dtype=float),
        run_on=np.array(run_on),
        reaches=np.array(reaches),
    )


def lay_raster(part, brush: Brush, raster, continue_turn_rate: bool = True) -> RasterPath:
    """The strokes over ``part`` (:func:`~.strokes.part_strokes`) joined into one raster.

    ``auto`` lays the horizontal raster's strokes (:meth:`~.strokes.Raster.axes`);
    ``continue_turn_rate``: as for :func:`join_strokes`. Nothing is kept between calls:
    the pipeline (:func:`~sprayplan.painting.paint.paint`) lays each candidate once.
    """
    if raster.direction is Direction.AUTO:
        raster = dataclasses.replace(raster, direction=Direction.HORIZONTAL)
    strokes = part_strokes(part, brush, raster)
    return join_strokes(strokes, brush, continue_turn_rate=continue_turn_rate)
