"""Trajectory: the time-stamped result, its point-wise evaluation and its own limit check.

The derivatives ``qd``, ``qdd`` and ``qddd`` are finite differences of the joint samples at
the output period, the same numbers a controller or an outside check would compute from the
CSV; :meth:`Trajectory.check` compares them, the joint samples themselves (against the
position limits) and the TCP speed by forward kinematics of the joint samples with the limits.
Both run compiled where the compiled kernels are in use (:mod:`~sprayplan.kernels.compiled`),
with the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..kernels import compiled
from .limits import Limits

__all__ = ["Trajectory", "TrajectoryPoint", "LimitCheck", "finite_differences", "position_ratio"]


def finite_differences(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity, acceleration and jerk of samples ``q`` (m, n) at period ``dt`` [s].

    Velocity is the central difference (one-sided at the ends); acceleration the three-point
    second difference; jerk the four-point third difference, centred between samples and
    assigned to the later one. End values repeat their neighbour.
    """
    q = np.asarray(q, dtype=float)
    m = len(q)
    kernel = compiled.kernel()
    if kernel is not None and m >= 4 and q.ndim == 2:
        q = np.ascontiguousarray(q)
        qd, qdd, qddd = np.empty_like(q), np.empty_like(q), np.empty_like(q)
        kernel.finite_differences(q, float(dt), 2.0 * dt, dt**2, dt**3, qd, qdd, qddd)
        return qd, qdd, qddd
    qd = np.gradient(q, dt, axis=0) if m > 1 else np.zeros_like(q)
    qdd = np.zeros_like(q)
    qddd = np.zeros_like(q)
    if m >= 3:
        qdd[1:-1] = (q[2:] - 2 * q[1:-1] + q[:-2]) / dt**2
        qdd[0], qdd[-1] = qdd[1], qdd[-2]
    if m >= 4:
        qddd[2:-1] = (q[3:] - 3 * q[2:-1] + 3 * q[1:-2] - q[:-3]) / dt**3
        qddd[:2], qddd[-1] = qddd[2], qddd[-2]
    return qd, qdd, qddd


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only float64 copy of ``a``: the limits' own kind of array.

    Whatever a caller's ``Limits`` holds, the compiled check then has one signature (numba
    compiles one per combination of writable and read-only arguments; the warm-up builds
    this one).
    """
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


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


def position_ratio(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """How far joint positions are into their range: ``|q - mid| / half_range``, per joint.

    0 in the middle of the range, 1 on either limit, above 1 beyond it (1.1: beyond the
    limit by a tenth of the half range). A joint with an infinite bound has ratio 0 inside
    its range and ``inf`` outside; a range of zero width, 0 at its value and ``inf`` off it.

    Args:
        q: (..., n) joint positions [rad or m].
        lower: (n,) lower position limits [rad or m].
        upper: (n,) upper position limits [rad or m].

    Returns:
        (..., n) the ratios.
    """
    q = np.asarray(q, dtype=float)
    inside = (q >= lower) & (q <= upper)
    bounded = np.isfinite(lower) & np.isfinite(upper)
    lo, hi = np.where(bounded, lower, -1.0), np.where(bounded, upper, 1.0)
    scaled = bounded & (hi > lo)
    half = np.where(scaled, 0.5 * (hi - lo), 1.0)
    ratio = np.where(scaled, np.abs(q - 0.5 * (lo + hi)) / half, 0.0)
    return np.where(inside | scaled, ratio, np.inf)


@dataclass(frozen=True)
class LimitCheck:
    """Worst ratio to each limit, from the dense samples (<= 1 means the limit holds).

    Attributes:
        joint_velocity: (n,) max |qd| / limit per joint.
        joint_acceleration: (n,) max |qdd| / limit per joint.
        joint_jerk: (n,) max |qddd| / limit per joint, or ``None`` without a jerk limit.
        speed: max TCP speed / desired speed.
        worst_time: name of each ratio -> time of its worst sample [s].
        joint_position: (n,) max :func:`position_ratio` per joint (``|q - mid| / half
            range``: 1 on a limit), or ``None`` without position limits.
    """

    joint_velocity: np.ndarray
    joint_acceleration: np.ndarray
    joint_jerk: np.ndarray | None
    speed: float
    worst_time: dict[str, float] = field(default_factory=dict)
    joint_position: np.ndarray | None = None

    @property
    def worst(self) -> float:
        """The largest of all ratios."""
        parts = [self.joint_velocity.max(), self.joint_acceleration.max(), self.speed]
        if self.joint_jerk is not None:
            parts.append(self.joint_jerk.max())
        if self.joint_position is not None:
            parts.append(self.joint_position.max())
        return float(max(parts))

    def ok(self, tolerance: float = 1e-9) -> bool:
        """True when every ratio is at most ``1 + tolerance``."""
        return self.worst <= 1.0 + tolerance

    def by_limit(
        self, joint_names: tuple[str, ...]
    ) -> tuple[dict[str, float], dict[str, str | None]]:
        """``(worst, joint)``: limit name -> worst ratio over the joints, and the joint at it.

        The names are ``joint_velocity``, ``joint_acceleration``, ``speed`` (joint ``None``)
        and, where checked, ``joint_jerk`` and ``joint_position``.
        """
        worst: dict[str, float] = {}
        who: dict[str, str | None] = {}
        per_joint = [
            ("joint_velocity", self.joint_velocity),
            ("joint_acceleration", self.joint_acceleration),
            ("joint_jerk", self.joint_jerk),
            ("joint_position", self.joint_position),
        ]
        for name, ratios in per_joint:
            if ratios is not None:
                worst[name] = float(ratios.max())
                who[name] = joint_names[int(np.argmax(ratios))]
        worst["speed"], who["speed"] = self.speed, None
        return worst, who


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
    ) -> Trajectory:
        """Build a trajectory from joint samples; the derivatives are finite differences."""
        qd, qdd, qddd = finite_differences(q, dt)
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
        self, limits: Limits, robot=None, tcp_positions: np.ndarray | None = None
    ) -> LimitCheck:
        """Worst ratio to every limit, joint by joint, on the dense samples.

        Positions are the samples themselves (:func:`position_ratio`, when ``limits`` has
        position limits); velocity uses both the forward and the central differences,
        acceleration and jerk the differences of :func:`finite_differences`; the TCP speed
        comes from forward kinematics of the joint samples when ``robot`` (or their FK,
        ``tcp_positions``) is given, else from ``s``.
        """
        kernel = compiled.kernel()
        if kernel is not None and len(self.q) >= 2:
            return self._check_compiled(kernel, limits, robot, tcp_positions)
        fwd = np.abs(np.diff(self.q, axis=0)) / self.dt if len(self.q) > 1 else np.abs(self.qd)
        vel = np.vstack([fwd, np.abs(self.qd)]) if len(fwd) else np.abs(self.qd)
        times = {}

        def worst(values: np.ndarray, limit: np.ndarray, name: str, t: np.ndarray) -> np.ndarray:
            ratio = values / limit
            if ratio.size:
                j = np.unravel_index(np.argmax(ratio), ratio.shape)
                times[name] = float(t[j[0]])
            return ratio.max(axis=0) if ratio.size else np.zeros(len(limit))

        tv = np.concatenate([self.t[:-1], self.t]) if len(fwd) else self.t
        r_vel = worst(vel, limits.joint_velocity, "joint_velocity", tv)
        r_acc = worst(np.abs(self.qdd), limits.joint_acceleration, "joint_acceleration", self.t)
        r_jerk = None
        if limits.joint_jerk is not None:
            r_jerk = worst(np.abs(self.qddd), limits.joint_jerk, "joint_jerk", self.t)
        r_pos = None
        if limits.joint_lower is not None and limits.joint_upper is not None:
            ratio = position_ratio(self.q, limits.joint_lower, limits.joint_upper)
            r_pos = worst(ratio, np.ones(self.q.shape[1]), "joint_position", self.t)
        sp = self.tcp_speed(robot, tcp_positions)
        times["speed"] = float(self.t[int(np.argmax(sp))])
        return LimitCheck(r_vel, r_acc, r_jerk, float(sp.max() / limits.speed), times, r_pos)

    def _check_compiled(
        self, kernel, limits: Limits, robot, tcp_positions: np.ndarray | None
    ) -> LimitCheck:
        """:meth:`check` by the compiled kernel (:mod:`~.plan_kernel`): the same numbers."""
        M, n = self.q.shape
        vel, acc, jerk, pos_r = (np.empty(n) for _ in range(4))
        args = np.empty(4, dtype=np.int64)
        has_jerk = limits.joint_jerk is not None
        has_pos = limits.joint_lower is not None and limits.joint_upper is not None
        kernel.check(
            *(np.require(a, float, ["C", "W"]) for a in (self.q, self.qd, self.qdd, self.qddd)),
            float(self.dt),
            _read_only(limits.joint_velocity),
            _read_only(limits.joint_acceleration),
            _read_only(limits.joint_jerk if has_jerk else np.empty(0)),
            _read_only(limits.joint_lower if has_pos else np.zeros(n)),
            _read_only(limits.joint_upper if has_pos else np.zeros(n)),
            has_pos,
            vel,
            acc,
            jerk,
            pos_r,
            args,
        )
        row = int(args[0]) // n  # of the stacked forward and central differences
        times = {"joint_velocity": float(self.t[row if row < M - 1 else row - (M - 1)])}
        times["joint_acceleration"] = float(self.t[int(args[1]) // n])
        if has_jerk:
            times["joint_jerk"] = float(self.t[int(args[2]) // n])
        if has_pos:
            times["joint_position"] = float(self.t[int(args[3]) // n])
        if tcp_positions is None and robot is not None:
            tcp_positions = robot.fk_positions(self.q)
        peak = np.empty(2)
        kernel.speed_peak(
            np.ascontiguousarray(self.position if tcp_positions is None else tcp_positions),
            float(self.dt),
            peak,
        )
        times["speed"] = float(self.t[int(peak[1])])
        return LimitCheck(
            vel,
            acc,
            jerk if has_jerk else None,
            float(peak[0] / limits.speed),
            times,
            pos_r if has_pos else None,
        )

    def fraction_at_speed(self, speed: float, level: float = 0.95) -> float:
        """Fraction of the path length travelled at >= ``level`` x ``speed``."""
        ds = np.diff(self.s)
        fast = 0.5 * (self.v[1:] + self.v[:-1]) >= level * speed
        total = ds.sum()
        return float(ds[fast].sum() / total) if total > 0 else 0.0
