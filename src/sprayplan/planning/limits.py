"""Limits: the TCP speed and the joint position, velocity, acceleration and jerk limits, in SI.

A frozen dataclass with one value per joint (scalars are broadcast by :meth:`Limits.for_robot`);
arrays are stored read-only. Units are SI per joint type: rad, rad/s, ... for a revolute joint,
m, m/s, ... for a prismatic one (a rail). Degrees appear only in the scenario file's ``*_deg``
fields, which a prismatic joint refuses.

With them, what is measured against them: :class:`LimitCheck`, the worst ratio to each limit
on a trajectory's samples (:func:`position_ratio` for the positions), and
:class:`SpeedLimits`, the planner's stage 2, the speed the limits allow along the path.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ScenarioError

__all__ = ["LimitCheck", "Limits", "SpeedLimits", "position_ratio"]


def _per_joint(name: str, value: float | Sequence[float], n: int) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ScenarioError(
            name, value, f"needs one value or {n} values (one per joint), got {arr.size}"
        )
    for j, x in enumerate(arr):
        if not np.isfinite(x) and not (x == np.inf and name == "joint_velocity"):
            raise ScenarioError(name, value, f"joint {j + 1}: value must be finite, got {x}")
        if not x > 0:
            raise ScenarioError(name, value, f"joint {j + 1}: value must be > 0, got {x}")
    arr.setflags(write=False)
    return arr


def _positions(
    lower: Sequence[float] | None, upper: Sequence[float] | None, n: int
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Joint position limits: both or neither, (n,) each, not NaN, lower <= upper."""
    if lower is None and upper is None:
        return None, None
    if lower is None or upper is None:
        missing = "joint_lower" if lower is None else "joint_upper"
        raise ScenarioError(missing, None, "give both joint_lower and joint_upper, or neither")
    out = []
    for name, value in (("joint_lower", lower), ("joint_upper", upper)):
        arr = np.array(value, dtype=float)
        if arr.shape != (n,):
            raise ScenarioError(name, value, f"needs {n} values (one per joint), got {arr.size}")
        if np.isnan(arr).any():
            j = int(np.flatnonzero(np.isnan(arr))[0])
            raise ScenarioError(name, value, f"joint {j + 1}: value is not a number")
        arr.setflags(write=False)
        out.append(arr)
    lo, hi = out
    if (lo > hi).any():
        j = int(np.flatnonzero(lo > hi)[0])
        raise ScenarioError(
            "joint_lower", lower, f"joint {j + 1}: lower limit {lo[j]} above upper {hi[j]}"
        )
    return lo, hi


@dataclass(frozen=True, eq=False)
class Limits:
    """Everything the trajectory must respect.

    Attributes:
        speed: desired (and largest) TCP speed along the path [m/s].
        joint_acceleration: (n,) joint acceleration limits [rad/s^2; m/s^2 for a prismatic
            joint].
        joint_velocity: (n,) joint velocity limits [rad/s or m/s] (``inf`` allowed: no
            limit).
        joint_jerk: (n,) joint jerk limits [rad/s^3 or m/s^3], or ``None`` for no explicit
            limit.
        joint_lower: (n,) lower joint position limits [rad or m], or ``None`` for none
            (``-inf`` allowed per joint); :meth:`for_robot` takes the robot's.
        joint_upper: (n,) upper joint position limits [rad or m], or ``None`` (``inf``
            allowed).
    """

    speed: float
    joint_acceleration: np.ndarray
    joint_velocity: np.ndarray
    joint_jerk: np.ndarray | None = None
    joint_lower: np.ndarray | None = None
    joint_upper: np.ndarray | None = None

    def __post_init__(self) -> None:
        if isinstance(self.speed, bool) or not isinstance(self.speed, numbers.Real):
            raise ScenarioError("speed", self.speed, "must be a number [m/s]")
        object.__setattr__(self, "speed", float(self.speed))
        if not np.isfinite(self.speed):
            raise ScenarioError("speed", self.speed, "must be a finite number [m/s]")
        if not self.speed > 0:
            raise ScenarioError("speed", self.speed, "must be > 0 [m/s]")
        n = np.size(self.joint_acceleration)
        object.__setattr__(
            self, "joint_acceleration", _per_joint("joint_acceleration", self.joint_acceleration, n)
        )
        object.__setattr__(
            self, "joint_velocity", _per_joint("joint_velocity", self.joint_velocity, n)
        )
        if self.joint_jerk is not None:
            object.__setattr__(self, "joint_jerk", _per_joint("joint_jerk", self.joint_jerk, n))
        lower, upper = _positions(self.joint_lower, self.joint_upper, n)
        object.__setattr__(self, "joint_lower", lower)
        object.__setattr__(self, "joint_upper", upper)

    @property
    def n_joints(self) -> int:
        """Number of joints the limits are for."""
        return len(self.joint_acceleration)

    @classmethod
    def for_robot(
        cls,
        robot,
        speed: float,
        joint_acceleration: float | Sequence[float],
        joint_velocity: float | Sequence[float] | None = None,
        joint_jerk: float | Sequence[float] | None = None,
    ) -> Limits:
        """Limits for ``robot``: scalars broadcast to every joint, velocity from the robot.

        Args:
            robot: a :class:`~sprayplan.kinematics.robot.Robot`.
            speed: TCP speed [m/s].
            joint_acceleration: [rad/s^2 or m/s^2 per joint type], one value or one per
                joint.
            joint_velocity: [rad/s or m/s], one value or one per joint; the robot's if
                ``None``.
            joint_jerk: [rad/s^3 or m/s^3], one value or one per joint, or ``None``.
        """
        n = robot.n_joints
        qd = robot.qd_max if joint_velocity is None else joint_velocity
        return cls(
            speed=speed,
            joint_acceleration=_per_joint("joint_acceleration", joint_acceleration, n),
            joint_velocity=_per_joint("joint_velocity", qd, n),
            joint_jerk=None if joint_jerk is None else _per_joint("joint_jerk", joint_jerk, n),
            joint_lower=robot.q_lower,
            joint_upper=robot.q_upper,
        )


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
class SpeedLimits:
    """Stage 2: the constant-speed limits along the path.

    Attributes:
        qdd_constant: (m, n) joint accelerations at constant speed (Eq. 2) [rad/s^2].
        min_times: (m, n) per-joint minimum times (Eq. 3) [s].
        v_eq4: (m,) tangential speed limit of Eq. 4 [m/s].
        v_cap: (m,) the bound the passes respect: Eq. 4, the joint velocity cap, the
            curvature cap of the joint spline and, with a jerk limit, its jerk cap,
            whichever is lowest [m/s].
        v_accel: (m,) the part of ``v_cap`` that comes from the acceleration limits (Eq. 4
            and the curvature cap); it scales with the square root of those limits [m/s].
        dq: (m, n) ``q'(s)`` of the joint spline [rad/m].
        ddq: (m, n) ``q''(s)`` of the joint spline [rad/m^2].
    """

    qdd_constant: np.ndarray
    min_times: np.ndarray
    v_eq4: np.ndarray
    v_cap: np.ndarray
    v_accel: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
