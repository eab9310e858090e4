"""Baselines on the planner's own path and joint samples: a controller's linear move and TOPP-RA.

Both return a :class:`~sprayplan.planning.planner.Plan` built the way the planner builds its
own: a time law ``s(t)`` sampled at ``settings.output_dt``, joint positions from the same joint
spline ``q(s)`` (:func:`sprayplan.planning.planner.joint_spline`) and finite-difference
derivatives. Their ``check`` may show ratios above 1 (that is what they are for): nothing here
raises on a limit.

* :func:`plan_linear`: the controller's linear move (``ALGORITHM.md``): constant TCP speed
  along the path with trapezoidal start and stop ramps at a constant TCP acceleration, blind
  to the joint limits. (The stand-in for the manufacturer's method, which holds the joint
  limits by leaving the path, is :mod:`sprayplan.analysis.standin`, built on this move.)
  With ``duration`` the same motion is time-scaled (``s'(t) = s(t T0 / T)``) to that cycle
  time: speed times ``T0 / T``, acceleration times ``(T0 / T)^2``.
* :func:`plan_toppra`: TOPP-RA (the ``toppra`` package) on the same ``q(s)``, with the same joint
  velocity and acceleration limits and the TCP speed cap, on the path samples as its grid. It is
  the time-optimal reference: its duration is the lower bound, its jerk is unbounded.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..errors import PlanningError, ScenarioError, SprayPlanError
from ..kinematics.ik import JointPath
from ..kinematics.path import CartesianPath
from ..kinematics.robot import Robot
from . import timing
from .limits import Limits
from .planner import build_trajectory, joint_spline, solve_joint_path
from .results import Plan, PlannerSettings

__all__ = ["trapezoid", "plan_linear", "plan_toppra"]

_HUGE_VELOCITY = 1e6  # rad/s: stands for "no limit" in toppra's velocity constraint


def trapezoid(
    length: float, speed: float, acceleration: float, dt: float, duration: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trapezoidal time law along a path of ``length``, sampled every ``dt``.

    Accelerates at ``acceleration`` to ``speed``, cruises, and decelerates to rest; when the path
    is too short to reach ``speed`` the profile is a triangle. With ``duration`` the profile is
    time-scaled to last exactly ``duration`` (the shape is kept, speed and acceleration scale).

    Args:
        length: path length [m], > 0.
        speed: cruise speed [m/s], > 0.
        acceleration: ramp acceleration [m/s^2], > 0.
        dt: sample period [s].
        duration: cycle time to scale to [s], or ``None`` for the natural one.

    Returns:
        ``(t, s, v)``, each (M,): times ``k dt`` [s], arc length [m], speed [m/s]; the last
        sample is the first multiple of ``dt`` at or after the end, at rest at ``length``.
    """
    for name, value in (("speed", speed), ("tcp_acceleration", acceleration), ("dt", dt)):
        if not (np.isfinite(value) and value > 0):
            raise ScenarioError(name, value, "must be a finite number > 0")
    v_top = min(speed, float(np.sqrt(acceleration * length)))  # triangle if too short
    t_ramp = v_top / acceleration
    t_cruise = (length - v_top * t_ramp) / v_top
    natural = 2.0 * t_ramp + t_cruise
    if duration is None:
        duration = natural
    if not (np.isfinite(duration) and duration > 0):
        raise ScenarioError("duration", duration, "must be a finite number > 0 [s]")
    k = natural / duration  # time-scaling factor
    n_out = int(np.ceil(duration / dt - 1e-9)) + 1
    t = np.arange(n_out) * dt
    tau = np.clip(t * k, 0.0, natural)  # time on the natural profile
    t_dec = t_ramp + t_cruise
    s = np.where(
        tau <= t_ramp,
        0.5 * acceleration * tau**2,
        np.where(
            tau <= t_dec,
            0.5 * v_top * t_ramp + v_top * (tau - t_ramp),
            length - 0.5 * acceleration * (natural - tau) ** 2,
        ),
    )
    v = np.where(
        tau <= t_ramp,
        acceleration * tau,
        np.where(tau <= t_dec, v_top, acceleration * (natural - tau)),
    )
    s = np.clip(s, 0.0, length)
    s[-1], v[-1] = length, 0.0
    return t, s, k * np.maximum(v, 0.0)


def plan_linear(
    robot: Robot,
    path: CartesianPath,
    limits: Limits,
    settings: PlannerSettings | None = None,
    seed_q: np.ndarray | None = None,
    progress: Callable[[str, float], None] | None = None,
    *,
    joint_path: JointPath | None = None,
    tcp_acceleration: float = 2.0,
    duration: float | None = None,
) -> Plan:
    """The controller's linear move: constant TCP speed, trapezoidal ramps, blind to joint limits.

    Args:
        robot: the robot.
        path: the TCP path.
        limits: the limits; only ``limits.speed`` shapes the motion, the rest is checked.
        settings: planner settings (``sample_time`` for the IK samples, ``output_dt``).
        seed_q: (n,) IK seed [rad] when ``joint_path`` is computed here.
        progress: optional callback ``progress(stage, fraction_done)``.
        joint_path: the IK solution to reuse; computed from the planner's samples if ``None``.
        tcp_acceleration: TCP acceleration of the start and stop ramps [m/s^2].
        duration: time-scale the move to this cycle time [s] (``None``: run at
            ``limits.speed``).

    Returns:
        The plan, ``method="linear"``; ``check`` may hold ratios > 1.
    """
    settings = settings or PlannerSettings()
    timings: dict[str, float] = {}
    if joint_path is None:
        joint_path = solve_joint_path(robot, path, limits, settings, seed_q, progress, timings)
    if progress is not None:
        progress("linear", 0.0)
    clock = time.perf_counter()
    dt = settings.output_dt
    t, s, v = trapezoid(float(joint_path.s[-1]), limits.speed, tcp_acceleration, dt, duration)
    timings["profile"] = time.perf_counter() - clock
    return _finish(robot, path, joint_path, limits, (t, s, v), dt, timings, "linear", progress)


def _toppra_profile(joint_path: JointPath, limits: Limits, timings: dict[str, float]) -> np.ndarray:
    """TOPP-RA's path speed ``ds/dt`` (m,) [m/s] at the joint path's samples."""
    try:
        import toppra
        import toppra.algorithm
        import toppra.constraint
    except ImportError as exc:
        raise SprayPlanError(f"method toppra is not available: {exc}") from None

    class _VelocityAndSpeed(toppra.constraint.JointVelocityConstraint):
        """Joint velocity limits plus the TCP speed cap ``ds/dt <= speed`` (s is arc length)."""

        def __init__(self, vlim: np.ndarray, speed: float) -> None:
            super().__init__(vlim)
            self.speed = speed

        def compute_constraint_params(self, path, gridpoints):  # noqa: D102 (toppra's protocol)
            *params, xbound = super().compute_constraint_params(path, gridpoints)
            xbound = np.array(xbound, dtype=float)
            xbound[:, 1] = np.minimum(xbound[:, 1], self.speed**2)
            return (*params, xbound)

    ss = np.asarray(joint_path.s, dtype=float)
    vlim = np.where(np.isfinite(limits.joint_velocity), limits.joint_velocity, _HUGE_VELOCITY)
    clock = time.perf_counter()
    # toppra interpolates the same samples with its own cubic spline; the output is sampled
    # from the planner's quintic one, so its checked ratios can differ from 1 by a little
    spline = toppra.SplineInterpolator(ss, joint_path.q)
    instance = toppra.algorithm.TOPPRA(
        [
            _VelocityAndSpeed(vlim, limits.speed),
            toppra.constraint.JointAccelerationConstraint(np.asarray(limits.joint_acceleration)),
        ],
        spline,
        gridpoints=ss,
        solver_wrapper="seidel",
        parametrizer="ParametrizeConstAccel",
    )
    setup = time.perf_counter()
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    done = time.perf_counter()
    timings["toppra_setup"] = setup - clock
    timings["toppra_parameterize"] = done - setup
    timings["toppra_solve"] = done - clock
    code = instance.problem_data.return_code
    if sd is None or not np.all(np.isfinite(sd)):
        raise PlanningError(f"TOPP-RA found no parameterization of the joint path ({code})")
    return np.clip(np.asarray(sd, dtype=float), 0.0, limits.speed)


def plan_toppra(
    robot: Robot,
    path: CartesianPath,
    limits: Limits,
    settings: PlannerSettings | None = None,
    seed_q: np.ndarray | None = None,
    progress: Callable[[str, float], None] | None = None,
    *,
    joint_path: JointPath | None = None,
) -> Plan:
    """TOPP-RA on the same joint path ``q(s)``: the time-optimal reference.

    Constraints: the joint velocity and acceleration limits of ``limits`` and the TCP speed cap
    (a bound on ``ds/dt``, since ``s`` is arc length), on the path samples as the grid; rest to
    rest. The path speeds at the samples are turned into time with the planner's Eq. 9 rule
    (the step's average speed, exact for TOPP-RA's constant path acceleration per step) and
    resampled at ``settings.output_dt``; no filter is applied, so the jerk is unbounded.

    ``timings["toppra_solve"]`` is TOPP-RA's own time (interpolator, constraints and
    parameterization: ``toppra_setup`` + ``toppra_parameterize``).

    Raises:
        PlanningError: TOPP-RA found no parameterization.
    """
    settings = settings or PlannerSettings()
    timings: dict[str, float] = {}
    if joint_path is None:
        joint_path = solve_joint_path(robot, path, limits, settings, seed_q, progress, timings)
    if progress is not None:
        progress("toppra", 0.0)
    sd = _toppra_profile(joint_path, limits, timings)
    clock = time.perf_counter()
    s = joint_path.s
    t_k = timing.sample_times(s, sd)
    dt = settings.output_dt
    t, s_t, v_t = timing.resample(t_k, s, sd, dt)
    timings["time"] = time.perf_counter() - clock
    return _finish(robot, path, joint_path, limits, (t, s_t, v_t), dt, timings, "toppra", progress)


def _finish(
    robot: Robot,
    path: CartesianPath,
    joint_path: JointPath,
    limits: Limits,
    time_law: tuple[np.ndarray, np.ndarray, np.ndarray],
    dt: float,
    timings: dict[str, float],
    method: str,
    progress: Callable[[str, float], None] | None,
) -> Plan:
    """The output trajectory of a time law ``(t, s, v)`` and its check, as a :class:`Plan`."""
    clock = time.perf_counter()
    traj = build_trajectory(robot, path, joint_spline(joint_path), *time_law, dt)
    timings["output"] = time.perf_counter() - clock
    clock = time.perf_counter()
    check = traj.check(limits, robot)
    timings["check"] = time.perf_counter() - clock
    if progress is not None:
        progress(method, 1.0)
    return Plan(traj, joint_path, limits, None, check, timings, 0, method)
