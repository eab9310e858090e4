"""CartesianPath: the spray-gun tip's path, a B-spline through poses, and its samples.

Position is ``scipy.interpolate.make_interp_spline(u, P, k=3)`` through the waypoints with the
chord-length parameter ``u`` (cumulative distance between waypoints) and SciPy's default
(not-a-knot) end conditions; orientation is ``scipy.spatial.transform.RotationSpline`` over
the same ``u``. With two waypoints the spline is the straight segment (k = 1), with three a
quadratic (k = 2).

The planner works in the true arc length ``s`` [m]: it is integrated numerically (Gauss-
Legendre on a fine subdivision of every knot span) and inverted by Newton's method, so the
samples of :meth:`CartesianPath.sample` are a constant arc length ``ds`` apart (Eq. 1 of the
paper), not a first-order step in ``u``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline, make_interp_spline
from scipy.spatial.transform import Rotation, RotationSpline

from .errors import PathError

__all__ = ["CartesianPath", "PathSamples"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_SUBDIVISIONS = 32  # arc-length table points per knot span
_DUPLICATE_TOL = 1e-9  # m: waypoints closer than this are the same point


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
        return half * (self._speed_u(nodes.ravel()).reshape(nodes.shape) @ _GL_W)

    def s_of_u(self, u: np.ndarray) -> np.ndarray:
        """Arc length [m] at spline parameters ``u``."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, self.u_waypoints[-1])
        i = np.clip(np.searchsorted(self._u_grid, u, side="right") - 1, 0, len(self._u_grid) - 2)
        return self._s_grid[i] + self._integrate(self._u_grid[i], u)

    def u_of_s(self, s: np.ndarray) -> np.ndarray:
        """Spline parameter at arc lengths ``s`` [m] (Newton on the arc-length integral)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        i = np.clip(np.searchsorted(self._s_grid, s, side="right") - 1, 0, len(self._s_grid) - 2)
        s0 = self._s_grid[i]
        u0, u1 = self._u_grid[i], self._u_grid[i + 1]
        u = np.clip(self._u_guess(s), u0, u1)
        for _ in range(6):
            err = s0 + self._integrate(u0, u) - s
            speed = np.maximum(self._speed_u(u), 1e-12)
            u = np.clip(u - err / speed, u0, u1)
            if np.max(np.abs(err), initial=0.0) < 1e-12:
                break
        return u

    # ------------------------------------------------------------------ evaluation
    def pose(self, s: np.ndarray) -> tuple[np.ndarray, Rotation]:
        """TCP positions (m, 3) [m] and orientations at arc lengths ``s`` (m,) [m]."""
        u = self.u_of_s(np.atleast_1d(s))
        return self._pos(u), self._rot(u)

    def pose_at_u(self, u: np.ndarray) -> tuple[np.ndarray, Rotation]:
        """TCP positions (m, 3) [m] and orientations at spline parameters ``u`` (m,)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        return self._pos(u), self._rot(u)

    def position(self, s: np.ndarray) -> np.ndarray:
        """TCP positions (m, 3) [m] at arc lengths ``s`` (m,) [m]."""
        return self._pos(self.u_of_s(np.atleast_1d(s)))

    def tangent(self, u: np.ndarray) -> np.ndarray:
        """Pose derivative with respect to arc length at spline parameters ``u``: (m, 6).

        Linear part: unit tangent [-]; angular part: angular rate per metre [rad/m], both in
        base-frame axes.
        """
        u = np.atleast_1d(np.asarray(u, dtype=float))
        du = self._dpos(u)
        speed = np.maximum(np.linalg.norm(du, axis=1, keepdims=True), 1e-12)
        # scipy's angular rate is in the moving (body) frame; the planner wants base axes
        omega = self._rot(u).apply(np.atleast_2d(self._rot(u, 1)))
        return np.hstack([du / speed, omega / speed])

    def sample(self, ds: float) -> PathSamples:
        """Samples a constant arc length ``ds`` [m] apart (Eq. 1); the last step may be shorter.

        A last step shorter than ``ds / 4`` is merged into the one before it, so that no step is
        degenerate.
        """
        if not (np.isfinite(ds) and ds > 0):
            raise PathError(f"sample step must be positive, got {ds}")
        n_full = int(np.floor(self.length / ds + 1e-9))
        s = np.arange(n_full + 1) * ds
        if self.length - s[-1] > 0.25 * ds or len(s) == 1:
            s = np.append(s, self.length)
        else:
            s[-1] = self.length
        return self.samples_at(s)

    def samples_at(self, s: np.ndarray) -> PathSamples:
        """Samples at the given increasing arc lengths ``s`` (m,) [m], first 0, last the length."""
        s = np.asarray(s, dtype=float)
        u = self.u_of_s(s)
        u[s <= 0.0] = 0.0
        u[s >= self.length] = self.u_waypoints[-1]
        return PathSamples(
            s=s,
            u=u,
            position=self._pos(u),
            rotation=self._rot(u),
            tangent=self.tangent(u),
            waypoint_s=self.s_of_u(self.u_waypoints),
            waypoint_numbers=self.waypoint_indices,
        )
