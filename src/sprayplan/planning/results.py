"""The planner's settings and result types: what goes into a plan and what comes out.

:class:`PlannerSettings` (frozen, validated) configures the stages; :class:`Plan` is the
verified result, with the intermediate profiles (:class:`SpeedLimits`, :class:`SpeedStages`)
for inspection and :meth:`Plan.summary` for the figures a user reads first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ..errors import LimitViolation, ScenarioError
from ..kinematics.ik import IKSettings, JointPath
from .limits import LimitCheck, Limits, SpeedLimits
from .trajectory import Trajectory

__all__ = [
    "Method",
    "PlannerSettings",
    "SpeedLimits",
    "SpeedStages",
    "Summary",
    "Plan",
    "format_summary",
]


class Method(str, Enum):
    """Which speed-profile method to run."""

    LOOKAHEAD = "lookahead"
    """The look-ahead with each step solved exactly in the phase plane (default)."""
    LOOKAHEAD_PAPER = "lookahead-paper"
    """The paper's Eq. 7 rule, repeated at a step a bounded number of times."""


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of the planner (all have sensible defaults).

    Attributes:
        sample_time: ``T`` of Eq. 1 [s]; path samples are ``speed * T`` apart.
        output_dt: output sample period [s].
        space_half_width: half-width of the centred space filter [samples].
        time_window: shortest length of the causal time filter [s] (it grows to honour a
            jerk limit); without a jerk limit, ``2 qdd_lim / time_window`` also caps the
            path's geometric jerk (the README gives the measured trade-off).
        margin: fraction of each joint limit the passes aim for, leaving room for the filters.
        max_refinements: how many verify-and-tighten rounds are allowed.
        significant_spacing: spacing of the regularly sampled significant points [samples].
        paper_repeats: applications of Eq. 7 allowed per step (paper variant).
        method: which profile method to run.
        ik: settings of the inverse kinematics.
    """

    sample_time: float = 0.004
    output_dt: float = 0.004
    space_half_width: int = 4
    time_window: float = 0.08
    margin: float = 0.97
    max_refinements: int = 60
    significant_spacing: int = 25
    paper_repeats: int = 200
    method: Method = Method.LOOKAHEAD
    ik: IKSettings = field(default_factory=IKSettings)

    def __post_init__(self) -> None:
        for name in ("sample_time", "output_dt", "time_window"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ScenarioError(name, value, "must be a finite number > 0 [s]")
        if not 0 < self.margin <= 1:
            raise ScenarioError("margin", self.margin, "must be in (0, 1]")
        if self.space_half_width < 0:
            raise ScenarioError("space_half_width", self.space_half_width, "must be >= 0")
        object.__setattr__(self, "method", Method(self.method))


@dataclass(frozen=True, eq=False)
class SpeedStages:
    """The speed profile after each stage, for inspection and the report (paper Fig. 2).

    Attributes:
        s: (m,) arc length of the path samples [m].
        v_eq4: (m,) Eq. 4 limit [m/s].
        v_cap: (m,) the cap after all refinements [m/s].
        v_passes: (m,) after the look-ahead passes [m/s].
        v_space: (m,) after the space filter [m/s].
        t_time: (M,) output times [s].
        v_time: (M,) after the time filter [m/s].
        significant: indices of the significant points.
    """

    s: np.ndarray
    v_eq4: np.ndarray
    v_cap: np.ndarray
    v_passes: np.ndarray
    v_space: np.ndarray
    t_time: np.ndarray
    v_time: np.ndarray
    significant: np.ndarray


@dataclass(frozen=True)
class Summary:
    """Summary figures of a plan.

    Attributes:
        duration: [s]; length: path length [m]; samples: path samples;
        worst: name of each limit (``joint_position`` when the limits have positions,
            ``joint_velocity``, ``joint_acceleration``, ``joint_jerk`` when limited,
            ``speed``) -> worst ratio over all joints (<= 1: holds);
        worst_joint: name of each limit -> the joint with the worst ratio (None for speed);
        fraction_at_speed: fraction of the length at >= 95 % of the desired speed;
        refinements: verify-and-tighten rounds used;
        timings: stage -> planning time [s].
    """

    method: str
    duration: float
    length: float
    samples: int
    worst: dict[str, float]
    worst_joint: dict[str, str | None]
    fraction_at_speed: float
    refinements: int
    timings: dict[str, float]


@dataclass(frozen=True, eq=False)
class Plan:
    """The result of :func:`plan`.

    Attributes:
        trajectory: the verified output.
        joint_path: the IK solution along the path samples.
        limits: the limits planned for.
        stages: intermediate speed profiles (``None`` for methods without stages).
        check: worst ratio to each limit on the final output.
        timings: planning time per stage [s].
        refinements: verify-and-tighten rounds used.
        method: the method that made the profile.
    """

    trajectory: Trajectory
    joint_path: JointPath
    limits: Limits
    stages: SpeedStages | None
    check: LimitCheck
    timings: dict[str, float]
    refinements: int
    method: str

    def summary(self) -> Summary:
        """The summary figures."""
        worst, who = self.check.by_limit(self.trajectory.joint_names)
        return Summary(
            method=self.method,
            duration=self.trajectory.duration,
            length=self.trajectory.length,
            samples=len(self.joint_path.s),
            worst=worst,
            worst_joint=who,
            fraction_at_speed=self.trajectory.fraction_at_speed(self.limits.speed),
            refinements=self.refinements,
            timings=dict(self.timings),
        )

    def violation(self, tolerance: float = 1e-9) -> LimitViolation | None:
        """The worst limit the trajectory breaks (ratio > ``1 + tolerance``), or ``None``.

        For ``joint_position`` the error's ``value`` and ``limit`` are the distance from
        the middle of the joint's range and its half width [rad or m] (their ratio is the
        check's), and its message gives the position and the range.
        """
        c, names = self.check, self.trajectory.joint_names
        lim = self.limits
        candidates: list[tuple[float, str, str | None, float]] = [
            (c.speed, "speed", None, lim.speed)
        ]
        per_joint = [
            ("joint_velocity", c.joint_velocity, lim.joint_velocity),
            ("joint_acceleration", c.joint_acceleration, lim.joint_acceleration),
        ]
        if c.joint_jerk is not None and lim.joint_jerk is not None:
            per_joint.append(("joint_jerk", c.joint_jerk, lim.joint_jerk))
        if c.joint_position is not None and lim.joint_lower is not None:
            half = 0.5 * (lim.joint_upper - lim.joint_lower)
            per_joint.append(("joint_position", c.joint_position, half))
        for name, ratios, limit in per_joint:
            j = int(np.argmax(ratios))
            candidates.append((float(ratios[j]), name, names[j], float(limit[j])))
        ratio, name, joint, limit = max(candidates, key=lambda c: c[0])
        if ratio <= 1.0 + tolerance:
            return None
        time = c.worst_time.get(name, float("nan"))
        err = LimitViolation(name, joint, time, ratio * limit, limit)
        if name == "joint_position":
            err.args = (self._position_message(names.index(joint), ratio, time),)
        return err

    def _position_message(self, j: int, ratio: float, time: float) -> str:
        """The one line for joint ``j`` outside its range at ``time``."""
        tr, lim = self.trajectory, self.limits
        k = int(np.argmin(np.abs(tr.t - time))) if np.isfinite(time) else 0
        q, lo, hi = float(tr.q[k, j]), float(lim.joint_lower[j]), float(lim.joint_upper[j])
        side = f"{q - hi:.3g} above its upper" if q > hi else f"{lo - q:.3g} below its lower"
        return (
            f"joint_position of joint {tr.joint_names[j]} is {q:.9g}, {side} limit "
            f"(range [{lo:.9g}, {hi:.9g}]; ratio {ratio:.7f} = distance from mid-range / "
            f"half range) at t = {time:.4f} s"
        )

    def table(self) -> str:
        """The summary figures as a plain-text table (units in the row labels)."""
        return format_summary(self)


_LIMIT_LABELS = {
    "joint_position": "joint position",
    "joint_velocity": "joint velocity",
    "joint_acceleration": "joint acceleration",
    "joint_jerk": "joint jerk",
    "speed": "TCP speed",
}


def format_summary(plan: Plan) -> str:
    """The plan's summary figures as a plain-text table (units in the row labels)."""
    sm = plan.summary()
    rows = [
        ("method", sm.method),
        ("desired TCP speed [m/s]", f"{plan.limits.speed:.4g}"),
        ("duration [s]", f"{sm.duration:.3f}"),
        ("path length [m]", f"{sm.length:.3f}"),
        ("path samples", f"{sm.samples}"),
        ("output samples", f"{len(plan.trajectory.t)} every {plan.trajectory.dt * 1e3:g} ms"),
        ("length at >= 95 % speed [%]", f"{100 * sm.fraction_at_speed:.1f}"),
        ("refinements", f"{sm.refinements}"),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"{label:<{width}}  {value}" for label, value in rows]
    lines += ["", f"{'limit':<20}{'worst ratio [-]':>16}  {'holds':<6}joint"]
    order = [k for k in _LIMIT_LABELS if k in sm.worst] + [
        k for k in sm.worst if k not in _LIMIT_LABELS
    ]
    for key in order:
        ratio = sm.worst[key]
        holds = "yes" if ratio <= 1.0 + 1e-6 else "NO"
        joint = sm.worst_joint.get(key) or "-"
        lines.append(f"{_LIMIT_LABELS.get(key, key):<20}{ratio:>16.4f}  {holds:<6}{joint}")
    lines.append("(ratio = peak value / limit on the output samples; <= 1 means it holds)")
    if "joint_position" in sm.worst:
        lines.append("(joint position: |q - mid-range| / half range; 1 on a limit)")
    if sm.timings:
        lines += ["", f"{'planning stage':<20}{'time [ms]':>16}"]
        for stage, seconds in sm.timings.items():
            lines.append(f"{stage:<20}{seconds * 1e3:>16.1f}")
        lines.append(f"{'total':<20}{sum(sm.timings.values()) * 1e3:>16.1f}")
    return "\n".join(lines)
