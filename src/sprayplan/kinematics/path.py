"""CartesianPath: the spray-gun tip's path, a B-spline through poses, and its samples.

Position is ``scipy.interpolate.make_interp_spline(u, P, k=3)`` through the waypoints with the
chord-length parameter ``u`` (cumulative distance between waypoints) and SciPy's default
(not-a-knot) end conditions; orientation is ``scipy.spatial.transform.RotationSpline`` over
the same ``u``. With two waypoints the spline is the straight segment (k = 1), with three a
quadratic (k = 2).

The planner works in the true arc length ``s`` [m]: it is integrated numerically (Gauss-
Legendre on a fine subdivision of every knot span) and inverted by Newton's method, so the
samples of :meth:`CartesianPath.sample` are a constant arc length ``ds`` apart (Eq. 1 of the
paper), not a first-order step in ``u``. With the compiled path stages
(:class:`CompiledPathStages`: a plan's choice, passed as ``stages``, else :func:`path_stages`,
the computation's own, :mod:`sprayplan.kernels.compiled`), the arc length, its inversion and
the position spline run compiled (:mod:`sprayplan.kernels.plan_kernel`: ``u_of_s`` 5.6x
faster on the 2292 samples of the paper's path, 1.65x on the panel job's 5592), within the
kernels' contract (the Gauss sums bit for bit, in the project's own order); the orientation
spline is SciPy's either way, and :meth:`CartesianPath.position_at_u` skips it where only
positions are needed.

A spline through waypoints can stray far from the straight lines between them: two waypoints
a micrometre apart make it swing around them, and a raster given by its corners only becomes
loops. :meth:`CartesianPath.polyline_deviations` measures, for each segment (the straight line
from one waypoint to the next), how far the spline between those two waypoints gets from it;
:meth:`CartesianPath.check_polyline_deviation` warns when that is more than the spacing of the
waypoints there (:data:`WARN_SPACING_RATIO`) and refuses when it is far more
(:data:`REFUSE_SPACING_RATIO`, :data:`REFUSE_SEGMENT_RATIO`). The paper's raster, whose
U-turns are shaped by waypoints 0.12 m from the stroke ends, strays at most 0.52x the spacing
(63 mm off a 1.79 m stroke, 47 mm off a 0.25 m U-turn): no warning.

Waypoints are numbered from 0 as in the caller's list (a dropped repeat keeps its number), in
every message.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from types import ModuleType
from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline, make_interp_spline
from scipy.spatial.transform import Rotation, RotationSpline

from ..errors import PathError
from ..kernels import compiled

__all__ = [
    "CartesianPath",
    "CompiledPathStages",
    "PathStages",
    "PathSamples",
    "PolylineDeviation",
    "WARN_SPACING_RATIO",
    "REFUSE_SPACING_RATIO",
    "REFUSE_SEGMENT_RATIO",
    "DEVIATION_FLOOR",
    "path_stages",
]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def gauss_sum(values: np.ndarray) -> np.ndarray:
    """``values @ _GL_W`` over the last axis (8 nodes), summed left to right, no BLAS.

    The project defines this order (the compiled arc length sums the same way), so the two
    agree bit for bit on any IEEE-754 machine; ``@`` would hand it to whichever BLAS kernel
    NumPy picks at run time, whose order (and last bit) differs between machines.
    """
    acc = values[..., 0] * _GL_W[0]
    for j in range(1, len(_GL_W)):
        acc = acc + values[..., j] * _GL_W[j]
    return acc


_SUBDIVISIONS = 32  # arc-length table points per knot span
_DUPLICATE_TOL = 1e-9  # m: waypoints closer than this are the same point
_DEVIATION_POINTS = 128  # spline points per segment where the deviation is measured

#: Warn when the spline strays from a segment more than this times the local spacing of the
#: waypoints (the shortest of the segment and its two neighbours). The paper's raster: 0.52.
WARN_SPACING_RATIO = 1.0
#: Refuse when it strays more than this times the local spacing ...
REFUSE_SPACING_RATIO = 10.0
#: ... or more than this times the segment's own length (the spline loops away from it).
REFUSE_SEGMENT_RATIO = 0.5
#: Deviations up to this never warn, and up to 10x this are never refused [m].
DEVIATION_FLOOR = 1e-3


def _length(x: float) -> str:
    """A length for a message: metres from 1 m up, millimetres below."""
    return f"{x:.3f} m" if x >= 1.0 else f"{x * 1e3:.3g} mm"


class PolylineDeviation(NamedTuple):
    """How far the spline strays from the straight segments between its waypoints.

    Attributes:
        deviation: the largest distance of the spline from the segment it spans [m].
        segment: index of that segment among the path's segments (0: the first two
            waypoints the path keeps).
        start: number of the segment's first waypoint in the caller's list (0-based).
        end: number of its second waypoint.
        length: the segment's length [m].
        spacing: the local spacing of the waypoints there: the shortest of the segment and
            its neighbours [m].
    """

    deviation: float
    segment: int
    start: int
    end: int
    length: float
    spacing: float


@dataclass(frozen=True, eq=False)
class PathSamples:
    """The path sampled at (nearly) constant arc-length steps.

    Attributes:
        s: (m,) arc length of each sample [m], ``s[0] = 0``, ``s[-1]`` = path length.
        u: (m,) spline parameter of each sample (chord length) [m].
        position: (m, 3) TCP positions in the base frame [m].
        rotation: the m TCP orientations (one scipy ``Rotation``).
        tangent: (m, 6) pose derivative with respect to ``s``: unit direction [-] then
            angular rate [rad/m], base-frame axes (the twist at unit speed).
        waypoint_s: (n,) arc length of each waypoint [m].
        waypoint_numbers: (n,) number of each waypoint in the caller's list (0-based; a
            dropped repeat leaves a gap).
    """

    s: np.ndarray
    u: np.ndarray
    position: np.ndarray
    rotation: Rotation
    tangent: np.ndarray
    waypoint_s: np.ndarray
    waypoint_numbers: np.ndarray

    def __len__(self) -> int:
        return len(self.s)

    def nearest_waypoint(self, s: float) -> int:
        """Number (in the caller's list) of the waypoint nearest in arc length to ``s``."""
        return int(self.waypoint_numbers[np.argmin(np.abs(self.waypoint_s - s))])


class CartesianPath:
    """A smooth TCP path through waypoints, parametrised by arc length.

    Args:
        positions: (n, 3) waypoint positions in the robot base frame [m], n >= 2.
        rotations: the n waypoint orientations (a scipy ``Rotation`` of length n).

    Consecutive waypoints at the same position are dropped with a warning; a
    :class:`~sprayplan.errors.PathError` is raised when fewer than two remain, or when two
    consecutive waypoints share a position but not an orientation.
    """

    def __init__(self, positions: np.ndarray, rotations: Rotation) -> None:
        P = np.asarray(positions, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3:
            raise PathError(f"waypoint positions must be (n, 3), got shape {P.shape}")
        if len(rotations) != len(P):
            raise PathError(f"{len(P)} waypoint positions but {len(rotations)} orientations")
        if not np.all(np.isfinite(P)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(P), axis=1))[0])
            raise PathError(f"waypoint {bad}: position is not finite")
        if len(P) < 2:
            raise PathError(f"a path needs at least 2 waypoints, got {len(P)}")
        quats = rotations.as_quat()
        keep = [0]
        for i in range(1, len(P)):
            if np.linalg.norm(P[i] - P[keep[-1]]) > _DUPLICATE_TOL:
                keep.append(i)
                continue
            angle = (rotations[i] * rotations[keep[-1]].inv()).magnitude()
            if angle > 1e-9:
                raise PathError(
                    f"waypoint {i} has the position of waypoint {keep[-1]} but another "
                    "orientation: a path cannot turn the gun on the spot"
                )
            warnings.warn(
                f"waypoint {i} repeats waypoint {keep[-1]}; dropped", UserWarning, stacklevel=2
            )
        if len(keep) < 2:
            raise PathError("a path needs at least 2 distinct waypoints; all are the same point")
        #: indices (into the caller's list) of the waypoints kept
        self.waypoint_indices = np.array(keep)
        self.positions = P[keep]
        self.rotations = Rotation.from_quat(quats[keep])
        chords = np.linalg.norm(np.diff(self.positions, axis=0), axis=1)
        self.u_waypoints = np.concatenate([[0.0], np.cumsum(chords)])
        n = len(self.positions)
        self.degree = min(3, n - 1)
        self._pos = make_interp_spline(self.u_waypoints, self.positions, k=self.degree)
        self._pos_c = np.ascontiguousarray(self._pos.c, dtype=float)
        self._dpos = self._pos.derivative()
        self._rot = RotationSpline(self.u_waypoints, self.rotations)
        self._build_arc_length_table()

    # ------------------------------------------------------------------ arc length
    def _speed_u(self, u: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self._dpos(u), axis=-1)

    def _build_arc_length_table(self) -> None:
        knots = self.u_waypoints
        grid = np.concatenate(
            [
                np.linspace(a, b, _SUBDIVISIONS, endpoint=False)
                for a, b in zip(knots[:-1], knots[1:], strict=True)
            ]
            + [[knots[-1]]]
        )
        self._u_grid = grid
        self._s_grid = np.concatenate([[0.0], np.cumsum(self._integrate(grid[:-1], grid[1:]))])
        self.length = float(self._s_grid[-1])
        if not self.length > 0:
            raise PathError("the path has zero length")
        # a cubic u(s) through the table: Newton's first guess (about 1e-7 m off on the
        # paper's path, against 4e-5 m for a monotone cubic), clipped to its bracket
        keep = np.concatenate([[True], np.diff(self._s_grid) > 0])
        self._u_guess = CubicSpline(self._s_grid[keep], grid[keep])

    def _integrate(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Arc length between spline parameters ``a`` and ``b`` (arrays), 8-point Gauss."""
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        half = 0.5 * (b - a)
        mid = 0.5 * (b + a)
        nodes = mid[..., None] + half[..., None] * _GL_X
        return half * gauss_sum(self._speed_u(nodes.ravel()).reshape(nodes.shape))

    def _kernel_args(self) -> tuple:
        """The arrays the compiled arc length needs (:mod:`~.plan_kernel`), built once.

        ``(guess coefficients (4, j, 1), guess breakpoints, derivative knots, derivative
        coefficients (c, 3), its degree, Gauss nodes, Gauss weights)``.
        """
        args = self.__dict__.get("_arc_kernel_args")
        if args is None:
            guess = self._u_guess
            args = (
                np.ascontiguousarray(guess.c, dtype=float).reshape(4, -1, 1),
                np.ascontiguousarray(guess.x, dtype=float),
                np.ascontiguousarray(self._dpos.t, dtype=float),
                np.ascontiguousarray(self._dpos.c, dtype=float),
                int(self._dpos.k),
                _GL_X,
                _GL_W,
            )
            self._arc_kernel_args = args
        return args

    def s_of_u(self, u: np.ndarray, stages: PathStages | None = None) -> np.ndarray:
        """Arc length [m] at spline parameters ``u``.

        ``stages``: the evaluations to use (:func:`path_stages`, the computation's, if ``None``).
        """
        u = np.clip(np.asarray(u, dtype=float), 0.0, self.u_waypoints[-1])
        return (stages or path_stages()).s_of_u(self, u)

    def u_of_s(self, s: np.ndarray, stages: PathStages | None = None) -> np.ndarray:
        """Spline parameter at arc lengths ``s`` [m] (Newton on the arc-length integral).

        ``stages`` as for :meth:`s_of_u`.
        """
        return (stages or path_stages()).u_of_s(self, np.asarray(s, dtype=float))

    # ------------------------------------------------------------------ evaluation
    def pose(self, s: np.ndarray, stages: PathStages | None = None) -> tuple[np.ndarray, Rotation]:
        """TCP positions (m, 3) [m] and orientations at arc lengths ``s`` (m,) [m]."""
        stages = stages or path_stages()
        u = self.u_of_s(np.atleast_1d(s), stages)
        return stages.spline_at(self, self._pos, u), self._rot(u)

    def pose_at_u(
        self, u: np.ndarray, stages: PathStages | None = None
    ) -> tuple[np.ndarray, Rotation]:
        """TCP positions (m, 3) [m] and orientations at spline parameters ``u`` (m,)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        return (stages or path_stages()).spline_at(self, self._pos, u), self._rot(u)

    def position_at_u(self, u: np.ndarray, stages: PathStages | None = None) -> np.ndarray:
        """TCP positions (m, 3) [m] at spline parameters ``u`` (m,), without orientations.

        The positions of :meth:`pose_at_u` (the same bits) for a fraction of its cost: the
        orientation spline is most of it (about 1.2 us of 1.25 us per point).
        """
        u = np.atleast_1d(np.asarray(u, dtype=float))
        return (stages or path_stages()).spline_at(self, self._pos, u)

    def position(self, s: np.ndarray, stages: PathStages | None = None) -> np.ndarray:
        """TCP positions (m, 3) [m] at arc lengths ``s`` (m,) [m]."""
        stages = stages or path_stages()
        return stages.spline_at(self, self._pos, self.u_of_s(np.atleast_1d(s), stages))

    def tangent(
        self,
        u: np.ndarray,
        rotation: Rotation | None = None,
        stages: PathStages | None = None,
    ) -> np.ndarray:
        """Pose derivative with respect to arc length at spline parameters ``u``: (m, 6).

        Linear part: unit tangent [-]; angular part: angular rate per metre [rad/m], both in
        base-frame axes. ``rotation``: the orientations at ``u`` when the caller has them
        (``self._rot(u)``, the same bits; they are half the cost).
        """
        u = np.atleast_1d(np.asarray(u, dtype=float))
        du = (stages or path_stages()).spline_at(self, self._dpos, u)
        speed = np.maximum(np.linalg.norm(du, axis=1, keepdims=True), 1e-12)
        # scipy's angular rate is in the moving (body) frame; the planner wants base axes
        rot = self._rot(u) if rotation is None else rotation
        omega = rot.apply(np.atleast_2d(self._rot(u, 1)))
        return np.hstack([du / speed, omega / speed])

    # ------------------------------------------------------------------ shape
    def polyline_deviations(self) -> np.ndarray:
        """How far the spline strays from each straight segment between its waypoints.

        Returns:
            (k - 1,) for the path's k waypoints (dropped repeats excluded): the largest
            distance [m] of the spline between waypoints i and i + 1 from the straight
            segment joining them, measured at 128 points per segment.
        """
        u = self.u_waypoints
        frac = np.linspace(0.0, 1.0, _DEVIATION_POINTS)
        grid = u[:-1, None] + (u[1:] - u[:-1])[:, None] * frac  # (k - 1, m)
        X = self._pos(grid.ravel()).reshape(*grid.shape, 3)
        a, b = self.positions[:-1, None, :], self.positions[1:, None, :]
        ab = b - a
        t = np.clip(np.sum((X - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
        return np.linalg.norm(X - (a + t[..., None] * ab), axis=-1).max(axis=1)

    def _segment_figures(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per segment: deviation, length, local spacing and the segment that sets it.

        The local spacing of segment i is the shortest of segments i - 1, i and i + 1.
        """
        dev = self.polyline_deviations()
        length = np.diff(self.u_waypoints)
        idx = np.arange(len(length))
        near = np.stack([np.maximum(idx - 1, 0), idx, np.minimum(idx + 1, len(length) - 1)])
        shortest = near[np.argmin(length[near], axis=0), idx]
        return dev, length, length[shortest], shortest

    def polyline_deviation(self) -> PolylineDeviation:
        """The segment where the spline strays farthest relative to the waypoints' spacing.

        The ratio compared is ``deviation / spacing`` (what :meth:`check_polyline_deviation`
        judges); the result holds that segment's figures.
        """
        dev, length, spacing, _ = self._segment_figures()
        i = int(np.argmax(dev / spacing))
        return PolylineDeviation(
            float(dev[i]),
            i,
            int(self.waypoint_indices[i]),
            int(self.waypoint_indices[i + 1]),
            float(length[i]),
            float(spacing[i]),
        )

    def check_polyline_deviation(self) -> PolylineDeviation:
        """Warn, or refuse, where the spline strays far from the waypoints' polyline.

        Between two waypoints the spline rounds the corners, by up to about half the spacing
        of the waypoints there on well-spaced waypoints (the paper's raster: 0.52x). It
        warns (:class:`UserWarning`) where it strays more than :data:`WARN_SPACING_RATIO`
        times that spacing (and more than :data:`DEVIATION_FLOOR`), and refuses where it
        strays more than :data:`REFUSE_SPACING_RATIO` times the spacing or more than
        :data:`REFUSE_SEGMENT_RATIO` times the segment's own length (and more than 10x the
        floor).

        Returns:
            The worst segment's figures (also when nothing is wrong).

        Raises:
            PathError: the spline strays far more than the waypoints could mean (the message
                gives the figure and the waypoint numbers).
        """
        dev, length, spacing, shortest = self._segment_figures()
        refuse = (dev > 10 * DEVIATION_FLOOR) & (
            (dev > REFUSE_SPACING_RATIO * spacing) | (dev > REFUSE_SEGMENT_RATIO * length)
        )
        worst = self.polyline_deviation()
        if refuse.any():
            i = int(np.argmax(np.where(refuse, dev, -np.inf)))
            raise PathError(
                f"{self._strays(i, dev, length, shortest)}; refused above "
                f"{REFUSE_SPACING_RATIO:g}x the spacing or {REFUSE_SEGMENT_RATIO:g}x the segment: "
                "check for waypoints that nearly coincide, or add waypoints where the path turns"
            )
        warn = (dev > DEVIATION_FLOOR) & (dev > WARN_SPACING_RATIO * spacing)
        if warn.any():
            i = int(np.argmax(np.where(warn, dev / spacing, -np.inf)))
            warnings.warn(
                f"{self._strays(i, dev, length, shortest)}; add waypoints where the path "
                "turns if that is not meant",
                UserWarning,
                stacklevel=2,
            )
        return worst

    def _strays(self, i: int, dev: np.ndarray, length: np.ndarray, shortest: np.ndarray) -> str:
        """The words for segment ``i`` straying ``dev[i]`` from its straight line."""
        wp = self.waypoint_indices
        j = int(shortest[i])
        if j == i:
            spacing = "its waypoints"
        else:
            spacing = f"waypoints {wp[j]} and {wp[j + 1]} beside it"
        return (
            f"the path between waypoints {wp[i]} and {wp[i + 1]} strays {_length(dev[i])} "
            f"from the straight line between them, {dev[i] / length[j]:.3g}x the spacing "
            f"of the waypoints there (segment {_length(length[i])} long, {spacing} "
            f"{_length(length[j])} apart)"
        )

    def sample(self, ds: float, stages: PathStages | None = None) -> PathSamples:
        """Samples a constant arc length ``ds`` [m] apart (Eq. 1); the last step may be shorter.

        A last step shorter than ``ds / 4`` is merged into the one before it, so that no step is
        degenerate. ``stages``: the evaluations to use (:func:`path_stages` if ``None``).
        """
        if not (np.isfinite(ds) and ds > 0):
            raise PathError(f"sample step must be positive, got {ds}")
        n_full = int(np.floor(self.length / ds + 1e-9))
        s = np.arange(n_full + 1) * ds
        if self.length - s[-1] > 0.25 * ds or len(s) == 1:
            s = np.append(s, self.length)
        else:
            s[-1] = self.length
        return self.samples_at(s, stages)

    def samples_at(self, s: np.ndarray, stages: PathStages | None = None) -> PathSamples:
        """Samples at the given increasing arc lengths ``s`` (m,) [m], first 0, last the length."""
        stages = stages or path_stages()
        s = np.asarray(s, dtype=float)
        u = self.u_of_s(s, stages)
        u[s <= 0.0] = 0.0
        u[s >= self.length] = self.u_waypoints[-1]
        rotation = self._rot(u)
        return PathSamples(
            s=s,
            u=u,
            position=stages.spline_at(self, self._pos, u),
            rotation=rotation,
            tangent=self.tangent(u, rotation, stages),
            waypoint_s=self.s_of_u(self.u_waypoints, stages),
            waypoint_numbers=self.waypoint_indices,
        )


# ---------------------------------------------------------------------- the evaluations
@dataclass(frozen=True)
class PathStages:
    """The path's arc length, its inversion and its position spline, by NumPy and SciPy.

    The reference arithmetic; :class:`CompiledPathStages` repeats it with the compiled
    kernels. The planning stages (:mod:`sprayplan.planning.stages`) extend both, so that one
    object, chosen once per plan, carries every stage down to the path.
    """

    def s_of_u(self, path: CartesianPath, u: np.ndarray) -> np.ndarray:
        """(m,) arc length [m] at spline parameters ``u`` (m,), already clipped to the path."""
        i = np.clip(np.searchsorted(path._u_grid, u, side="right") - 1, 0, len(path._u_grid) - 2)
        return path._s_grid[i] + path._integrate(path._u_grid[i], u)

    def u_of_s(self, path: CartesianPath, s: np.ndarray) -> np.ndarray:
        """(m,) spline parameters at arc lengths ``s`` (m,) [m] (Newton on the integral)."""
        s = np.clip(s, 0.0, path.length)
        i = np.clip(np.searchsorted(path._s_grid, s, side="right") - 1, 0, len(path._s_grid) - 2)
        s0 = path._s_grid[i]
        u0, u1 = path._u_grid[i], path._u_grid[i + 1]
        u = np.clip(path._u_guess(s), u0, u1)
        for _ in range(6):
            err = s0 + path._integrate(u0, u) - s
            speed = np.maximum(path._speed_u(u), 1e-12)
            u = np.clip(u - err / speed, u0, u1)
            if np.max(np.abs(err), initial=0.0) < 1e-12:
                break
        return u

    def spline_at(self, path: CartesianPath, spline, u: np.ndarray) -> np.ndarray:
        """``spline(u)`` for the path's position spline or its derivative, u (m,): (m, 3)."""
        return spline(u)


@dataclass(frozen=True)
class CompiledPathStages(PathStages):
    """:class:`PathStages` by the compiled kernels (:mod:`sprayplan.kernels.plan_kernel`).

    Attributes:
        kernel: the loaded kernels' module. Inputs that are not a non-empty 1-D array go to
            the NumPy evaluations, which handle every shape.
    """

    kernel: ModuleType

    def s_of_u(self, path: CartesianPath, u: np.ndarray) -> np.ndarray:
        """:meth:`PathStages.s_of_u` compiled (the NumPy one off a 1-D array)."""
        if u.ndim != 1 or not len(u):
            return super().s_of_u(path, u)
        out = np.empty(len(u))
        self.kernel.s_of_u(
            u, path.u_waypoints[-1], path._u_grid, path._s_grid, *path._kernel_args()[2:], out
        )
        return out

    def u_of_s(self, path: CartesianPath, s: np.ndarray) -> np.ndarray:
        """:meth:`PathStages.u_of_s` compiled (the NumPy one off a 1-D array)."""
        if s.ndim != 1 or not len(s):
            return super().u_of_s(path, s)
        out = np.empty(len(s))
        self.kernel.u_of_s(
            np.ascontiguousarray(s),
            path.length,
            path._s_grid,
            path._u_grid,
            *path._kernel_args(),
            out,
        )
        return out

    def spline_at(self, path: CartesianPath, spline, u: np.ndarray) -> np.ndarray:
        """:meth:`PathStages.spline_at` compiled (SciPy's off a 1-D array)."""
        if u.ndim != 1 or not len(u):
            return spline(u)
        out = np.empty((len(u), 3))
        c = path._pos_c if spline is path._pos else path._kernel_args()[3]
        self.kernel.bspline_eval(spline.t, c, spline.k, np.ascontiguousarray(u), 0, out)
        return out


_NUMPY_PATH = PathStages()


def path_stages() -> PathStages:
    """The path evaluations of the computation in progress (:func:`~.compiled.kernel`).

    The one place the path's evaluations read that choice; a plan makes it once and passes
    its stages down instead.
    """
    kernel = compiled.kernel()
    return _NUMPY_PATH if kernel is None else _compiled_path(kernel)


@functools.cache
def _compiled_path(kernel: ModuleType) -> CompiledPathStages:
    return CompiledPathStages(kernel)
