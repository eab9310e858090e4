"""The motion a controller program commands, rebuilt from its knots, and its checks.

A program of timed joint moves (RAPID, KRL, Fanuc) commands knots at times; the controller
runs something between the joint-linear motion through them (the tolerance is checked on it)
and a smooth blend. :class:`RebuiltMotion` holds both models: the joint-linear
interpolation and a C2 cubic spline through the knots at their times with zero velocity at
both ends (the program starts and stops at rest). A URScript program streams servo samples:
its motion is those samples. :func:`check_motion` samples the smooth model at the
controller period and checks every joint limit (position, velocity, acceleration, jerk) and
the TCP speed where the gun paints; :func:`deviation` compares either model with the planned
TCP path at every planned sample, by forward kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ...kinematics.robot import Robot
from ...planning.limits import Limits
from ...planning.trajectory import Trajectory, finite_differences, position_ratio

__all__ = [
    "RebuiltMotion",
    "MotionCheck",
    "check_motion",
    "deviation",
    "RATIO_ALLOWANCE",
    "REFINE_MARGIN",
]

#: A ratio to a limit up to ``1 + RATIO_ALLOWANCE`` passes: none, every limit is held
#: strictly on the rebuilt motion. The room for the text's rounding (0.0001 deg, 1e-8 rad)
#: and the interpolation between knots comes from planning under the limits
#: (``controller.margin``, :func:`~.program.planning_limits`), not from a looser check.
RATIO_ALLOWANCE = 0.0
#: The knot refinement adds knots until every ratio is at most ``1 - REFINE_MARGIN``: the
#: rounding of the printed joints then cannot push a ratio over 1.
REFINE_MARGIN = 4e-4


@dataclass(frozen=True, eq=False)
class RebuiltMotion:
    """The motion a program commands.

    Attributes:
        times: (K,) knot (or servo sample) times [s], increasing, ``times[0] = 0``.
        q: (K, n) joint positions there [rad, URDF].
        period: the controller period [s].
        streamed: True for servo samples (URScript): the motion is the samples themselves.
    """

    times: np.ndarray
    q: np.ndarray
    period: float
    streamed: bool = False

    @property
    def duration(self) -> float:
        """The written cycle time [s]."""
        return float(self.times[-1])

    def linear(self, t: np.ndarray) -> np.ndarray:
        """(len(t), n) the joint-linear motion at times ``t`` (held after the end)."""
        t = np.clip(np.asarray(t, dtype=float), self.times[0], self.times[-1])
        return np.column_stack(
            [np.interp(t, self.times, self.q[:, j]) for j in range(self.q.shape[1])]
        )

    def spline(self, t: np.ndarray) -> np.ndarray:
        """(len(t), n) the C2 cubic spline through the knots (rest at both ends)."""
        if self.streamed or len(self.times) < 3:
            return self.linear(t)
        t = np.clip(np.asarray(t, dtype=float), self.times[0], self.times[-1])
        return CubicSpline(self.times, self.q, axis=0, bc_type="clamped")(t)

    def grid(self) -> np.ndarray:
        """The controller period grid over the program [s]."""
        n = int(np.ceil(self.duration / self.period - 1e-9))
        return np.arange(n + 1) * self.period

    def trajectory(self, robot: Robot, joint_names: tuple[str, ...]) -> Trajectory:
        """The motion the controller runs, sampled at its period, as a trajectory.

        Servo samples as they are; timed moves: the spline on the period grid.
        """
        t = self.times if self.streamed else self.grid()
        q = self.q if self.streamed else self.spline(t)
        pos = robot.fk_positions(q)
        steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(steps)])
        v = np.append(steps / self.period, 0.0)
        return Trajectory.from_samples(t, s, v, pos, q, joint_names, self.period)


def deviation(model_q: np.ndarray, planned_tcp: np.ndarray, robot: Robot) -> tuple[float, int]:
    """Largest TCP distance [m] of a model from the planned path, and its sample index.

    Args:
        model_q: (M, n) the model's joints at the planned sample times [rad].
        planned_tcp: (M, 3) the planned TCP positions [m].
        robot: the robot (forward kinematics).
    """
    d = np.linalg.norm(robot.fk_positions(model_q) - planned_tcp, axis=1)
    k = int(np.argmax(d))
    return float(d[k]), k


@dataclass(frozen=True, eq=False)
class MotionCheck:
    """Worst ratio to each limit on the rebuilt motion (<= 1 + allowance holds).

    Attributes:
        ratios: limit name -> worst ratio (``joint_position``, ``joint_velocity``,
            ``joint_acceleration``, ``joint_jerk`` where limited, ``speed`` where painting).
        joints: limit name -> the joint at the worst ratio (``None`` for the speed).
        times: limit name -> the time there [s].
        values, limits: limit name -> the value there and its limit (SI).
        bad: (S,) True at the motion's samples where a ratio exceeds the allowance.
        sample_times: (S,) the motion's sample times [s].
    """

    ratios: dict[str, float]
    joints: dict[str, str | None]
    times: dict[str, float]
    values: dict[str, float]
    limits: dict[str, float]
    bad: np.ndarray
    sample_times: np.ndarray

    @property
    def worst(self) -> float:
        """The largest ratio."""
        return max(self.ratios.values())

    def ok(self) -> bool:
        """True when every ratio is at most ``1 + RATIO_ALLOWANCE``."""
        return self.worst <= 1.0 + RATIO_ALLOWANCE

    def worst_limit(self) -> str:
        """The name of the limit with the largest ratio."""
        return max(self.ratios, key=lambda k: self.ratios[k])


def check_motion(
    traj: Trajectory,
    limits: Limits,
    robot: Robot,
    painting: np.ndarray | None = None,
    allowance: float = RATIO_ALLOWANCE,
) -> MotionCheck:
    """Every joint limit and the TCP speed (where ``painting``, (S,) bool) on ``traj``.

    ``bad`` marks the samples with a ratio above ``1 + allowance``.

    The differences are those of :meth:`Trajectory.check`: forward and central for the
    velocity, the three- and four-point ones for acceleration and jerk.
    """
    q, dt, t = traj.q, traj.dt, traj.t
    S, n = q.shape
    names = traj.joint_names
    qd, qdd, qddd = finite_differences(q, dt)
    fwd = np.vstack([np.abs(np.diff(q, axis=0)) / dt, np.zeros((1, n))]) if S > 1 else qd * 0
    per: dict[str, tuple[np.ndarray, np.ndarray]] = {
        "joint_velocity": (np.maximum(np.abs(qd), fwd), limits.joint_velocity),
        "joint_acceleration": (np.abs(qdd), limits.joint_acceleration),
    }
    if limits.joint_jerk is not None:
        per["joint_jerk"] = (np.abs(qddd), limits.joint_jerk)
    ratios, joints, times, values, lims = {}, {}, {}, {}, {}
    bad = np.zeros(S, dtype=bool)
    if limits.joint_lower is not None and limits.joint_upper is not None:
        r = position_ratio(q, limits.joint_lower, limits.joint_upper)
        k, j = np.unravel_index(int(np.argmax(r)), r.shape)
        ratios["joint_position"], joints["joint_position"] = float(r[k, j]), names[j]
        times["joint_position"] = float(t[k])
        values["joint_position"] = float(q[k, j])
        lower, upper = limits.joint_lower[j], limits.joint_upper[j]
        lims["joint_position"] = float(upper if q[k, j] >= 0.5 * (lower + upper) else lower)
        bad |= (r > 1 + allowance).any(axis=1)
    for name, (val, lim) in per.items():
        r = val / lim
        k, j = np.unravel_index(int(np.argmax(r)), r.shape)
        ratios[name], joints[name], times[name] = float(r[k, j]), names[j], float(t[k])
        values[name], lims[name] = float(val[k, j]), float(lim[j])
        bad |= (r > 1 + allowance).any(axis=1)
    pos = traj.position
    sp = np.append(np.linalg.norm(np.diff(pos, axis=0), axis=1) / dt, 0.0)
    if painting is not None:
        # a step is painting when either end is
        mask = painting | np.append(painting[1:], False)
        sp = np.where(mask, sp, 0.0)
    k = int(np.argmax(sp))
    ratios["speed"], joints["speed"] = float(sp[k] / limits.speed), None
    times["speed"] = float(t[k])
    values["speed"], lims["speed"] = float(sp[k]), float(limits.speed)
    bad |= sp / limits.speed > 1 + allowance
    return MotionCheck(ratios, joints, times, values, lims, bad, t)
