"""Trajectory: the time-stamped result, its point-wise evaluation and its own limit check.

The derivatives ``qd``, ``qdd`` and ``qddd`` are finite differences of the joint samples at
the output period, the same numbers a controller or an outside check would compute from the
CSV; :meth:`Trajectory.check` compares them, the joint samples themselves (against the
position limits) and the TCP speed by forward kinematics of the joint samples with the limits.
Both run by the stages they are given (:mod:`.stages`: NumPy or the compiled kernels, with the
same numbers), the computation's own (:func:`.stages.current`) where none are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .limits import LimitCheck, Limits, position_ratio
from .stages import NumpyStages, current

__all__ = ["Trajectory", "TrajectoryPoint", "LimitCheck", "finite_differences", "position_ratio"]


def finite_differences(
    q: np.ndarray, dt: float, stages: NumpyStages | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity, acceleration and jerk of samples ``q`` (m, n) at period ``dt`` [s].

    Velocity is the central difference (one-sided at the ends); acceleration the three-point
    second difference; jerk the four-point third difference, centred between samples and
    assigned to the later one. End values repeat their neighbour. ``stages``: NumPy or the
    compiled kernels (the same numbers; :func:`~.stages.current` if ``None``).
    """
    return (stages or current()).finite_differences(np.asarray(q, dtype=float), dt)


@dataclass(frozen=True)
class TrajectoryPoint:
    """The trajectory at one time.

    Attributes:
        t: time [s]; s: arc length [m]; v: TCP speed [m/s];
        q, qd, qdd, qddd: (n,) joint position [rad], velocity [rad/s], acceleration
            [rad/s^2] and jerk [rad/s^3].
    """

    t: float
    s: float
    v: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    qddd: np.ndarray


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A time-stamped joint trajectory along the path.

    Attributes:
        t: (M,) times [s], ``t[k] = k dt``.
        s: (M,) arc length of the nominal TCP position [m].
        v: (M,) TCP speed along the path [m/s].
        position: (M, 3) nominal TCP position on the path at ``s`` [m].
        q: (M, n) joint positions [rad].
        qd: (M, n) joint velocities [rad/s] (finite differences of ``q``).
        qdd: (M, n) joint accelerations [rad/s^2].
        qddd: (M, n) joint jerks [rad/s^3].
        joint_names: the n joint names.
        dt: sample period [s].
    """

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    position: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    qddd: np.ndarray
    joint_names: tuple[str, ...]
    dt: float

    @classmethod
    def from_samples(
        cls,
        t: np.ndarray,
        s: np.ndarray,
        v: np.ndarray,
        position: np.ndarray,
        q: np.ndarray,
        joint_names: tuple[str, ...],
        dt: float,
        stages: NumpyStages | None = None,
    ) -> Trajectory:
        """Build a trajectory from joint samples; the derivatives are finite differences.

        ``stages`` as for :func:`finite_differences`.
        """
        qd, qdd, qddd = finite_differences(q, dt, stages)
        return cls(t, s, v, position, q, qd, qdd, qddd, tuple(joint_names), float(dt))

    @property
    def duration(self) -> float:
        """Total time [s]."""
        return float(self.t[-1])

    @property
    def length(self) -> float:
        """Path length covered [m]."""
        return float(self.s[-1] - self.s[0])

    def at_time(self, time: float) -> TrajectoryPoint:
        """The trajectory at ``time`` [s], linearly interpolated between samples.

        Times before 0 or after the end are clamped (the robot is at rest there).
        """
        tt = float(np.clip(time, self.t[0], self.t[-1]))
        k = int(np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, len(self.t) - 2))
        w = (tt - self.t[k]) / (self.t[k + 1] - self.t[k]) if len(self.t) > 1 else 0.0

        def lerp(a: np.ndarray) -> np.ndarray:
            return a[k] if len(a) == 1 else (1 - w) * a[k] + w * a[k + 1]

        return TrajectoryPoint(
            tt,
            float(lerp(self.s)),
            float(lerp(self.v)),
            lerp(self.q),
            lerp(self.qd),
            lerp(self.qdd),
            lerp(self.qddd),
        )

    def tcp_speed(self, robot=None, tcp_positions: np.ndarray | None = None) -> np.ndarray:
        """(M,) TCP speed [m/s]: forward differences of FK(q) when a robot is given, else of s.

        ``tcp_positions`` (M, 3) are FK(q) already computed (they are used instead of the
        robot's). The last sample repeats the one before it.
        """
        if tcp_positions is not None:
            pos = tcp_positions
        elif robot is None:
            pos = self.position
        else:
            pos = robot.fk_positions(self.q)
        if len(pos) < 2:
            return np.zeros(len(pos))
        sp = np.linalg.norm(np.diff(pos, axis=0), axis=1) / self.dt
        return np.append(sp, sp[-1])

    def check(
        self,
        limits: Limits,
        robot=None,
        tcp_positions: np.ndarray | None = None,
        stages: NumpyStages | None = None,
    ) -> LimitCheck:
        """Worst ratio to every limit, joint by joint, on the dense samples.

        Positions are the samples themselves (:func:`position_ratio`, when ``limits`` has
        position limits); velocity uses both the forward and the central differences,
        acceleration and jerk the differences of :func:`finite_differences`; the TCP speed
        comes from forward kinematics of the joint samples when ``robot`` (or their FK,
        ``tcp_positions``) is given, else from ``s``. ``stages``: NumPy or the compiled
        kernels (the same numbers; :func:`~.stages.current` if ``None``).
        """
        return (stages or current()).check(self, limits, robot, tcp_positions)

    def fraction_at_speed(self, speed: float, level: float = 0.95) -> float:
        """Fraction of the path length travelled at >= ``level`` x ``speed``."""
        ds = np.diff(self.s)
        fast = 0.5 * (self.v[1:] + self.v[:-1]) >= level * speed
        total = ds.sum()
        return float(ds[fast].sum() / total) if total > 0 else 0.0
