"""A stand-in for the paper's "manufacturer's method": per-axis acceleration limiting.

What the paper says of the robot's original controller, and nothing more, is known: it was given
the same TCP speed (1000 mm/s) and the same joint acceleration limit (540 deg/s²), its cycle time
was similar to the look-ahead's, and it "cannot ensure" that the TCP speed stays below the
desired level (its Fig. 4). A controller that gets a joint acceleration limit, meets it, and yet
runs the TCP faster than told handles the limit in joint space, axis by axis, without knowing
the path: that is the stand-in here.

:func:`plan_axis_limited`:

1. The interpolator: the controller's linear move at the set speed
   (:func:`sprayplan.planning.baselines.plan_linear`), its joint setpoints ``q_ref(t)`` every
   ``output_dt`` (constant TCP speed, trapezoidal ramps, blind to the joint limits).
2. Each axis alone follows its setpoints with feed-forward and a critically damped correction,
   its acceleration clipped to the joint's limit (and its velocity to the joint's)::

       a_k = clip(qdd_ref_k + w^2 (q_ref_k - q_k) + 2 w (qd_ref_k - qd_k), -a_lim, a_lim)
       q_k+1 = 2 q_k - q_k-1 + a_k dt^2

   with ``qd_k = (q_k - q_k-1) / dt``, ``qd_ref`` and ``qdd_ref`` the same backward first and
   central second differences of the setpoints, and ``w`` = :data:`CATCH_UP_BANDWIDTH`
   (20 rad/s). Where the setpoints are within the limits the axis follows them exactly. Where
   they ask more (the raster's U-turns) the axis falls behind, then catches up: the axes no
   longer move together, the TCP leaves the path in the turn (by 11 cm on the paper's path)
   and overshoots the desired speed after it (by 42 %).
3. The move ends when every axis is within :data:`IN_POSITION` of the last setpoint and at rest.

The output's second differences are the ``a_k``: it holds the acceleration limit. Its ``s`` is
the arc length of the point of the path nearest to the TCP (FK of the output joints), kept
non-decreasing; ``position`` is that TCP (off the path in the turns), ``v`` its speed by forward
kinematics. :func:`path_deviation` gives the distance from the path.

This is a stand-in, not the real controller (whose method is proprietary): it matches what the
paper states, and its figures depend on ``w`` (``bench/torque_study.py`` shows 10-40 rad/s).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from ..kinematics.ik import JointPath
from ..kinematics.path import CartesianPath
from ..kinematics.robot import Robot
from ..planning.baselines import plan_linear
from ..planning.limits import Limits
from ..planning.planner import solve_joint_path
from ..planning.results import Plan, PlannerSettings
from ..planning.trajectory import Trajectory

__all__ = [
    "STANDIN",
    "STANDIN_LABEL",
    "CATCH_UP_BANDWIDTH",
    "IN_POSITION",
    "axis_limited_tracking",
    "plan_axis_limited",
    "path_deviation",
]

STANDIN = "axis-limited"
"""Method name of the stand-in in :mod:`sprayplan.analysis.compare`."""

STANDIN_LABEL = "controller stand-in: linear move, per-axis acceleration limit"

CATCH_UP_BANDWIDTH = 20.0
"""``w`` of each axis's critically damped catch-up [rad/s] (3.2 Hz)."""

IN_POSITION = 1e-6
"""An axis is in position within this of the last setpoint, and moves less per sample [rad]."""

_MAX_SETTLE = 5.0  # s: the catch-up after the last setpoint is given at most this long
_PATH_GRID = 1e-3  # m: spacing of the path points the TCP is projected on


def axis_limited_tracking(
    q_ref: np.ndarray,
    dt: float,
    acceleration: np.ndarray,
    velocity: np.ndarray,
    bandwidth: float = CATCH_UP_BANDWIDTH,
) -> np.ndarray:
    """Each axis follows ``q_ref`` alone, its acceleration and velocity clipped (step 2 above).

    Args:
        q_ref: (M, n) joint setpoints every ``dt``, at rest at both ends [rad].
        dt: setpoint period [s].
        acceleration: (n,) joint acceleration limits [rad/s^2].
        velocity: (n,) joint velocity limits [rad/s] (``inf`` allowed).
        bandwidth: ``w`` of the critically damped catch-up [rad/s].

    Returns:
        (K, n) joint positions every ``dt``, K >= M: the setpoints' time plus the catch-up
        until every axis is in position (:data:`IN_POSITION`); equal to ``q_ref`` where the
        setpoints never ask more than the limits.
    """
    q_ref = np.asarray(q_ref, dtype=float)
    m, n = q_ref.shape
    end = q_ref[-1]
    extra = int(np.ceil(_MAX_SETTLE / dt))
    # the setpoints, held at the last one after the end, one sample before the start (at rest)
    ref = np.vstack([q_ref[:1], q_ref, np.repeat(q_ref[-1:], extra + 1, axis=0)])
    qd_ref = np.diff(ref, axis=0) / dt  # qd_ref[k] = (ref_k - ref_k-1) / dt of sample k
    qdd_ref = (ref[2:] - 2.0 * ref[1:-1] + ref[:-2]) / dt**2
    total = m + extra
    kp, kd = bandwidth**2, 2.0 * bandwidth
    q = np.empty((total, n))
    q[0] = q_ref[0]
    v = np.zeros(n)
    a_lim = np.asarray(acceleration, dtype=float)
    v_lim = np.asarray(velocity, dtype=float)
    last = total - 1
    for k in range(total - 1):
        a = np.clip(qdd_ref[k] + kp * (ref[k + 1] - q[k]) + kd * (qd_ref[k] - v), -a_lim, a_lim)
        # the velocity limit: no acceleration that would carry the axis past it
        a = np.clip(a, (-v_lim - v) / dt, (v_lim - v) / dt)
        v = v + a * dt
        q[k + 1] = q[k] + v * dt
        if (
            k + 1 >= m - 1
            and np.all(np.abs(q[k + 1] - end) < IN_POSITION)
            and np.all(np.abs(v) * dt < IN_POSITION)
        ):
            last = k + 1
            break
    return q[: last + 1]


def _project(path: CartesianPath, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length of the nearest path point (non-decreasing) and the distance to it [m]."""
    grid = np.linspace(0.0, path.length, max(2, int(np.ceil(path.length / _PATH_GRID)) + 1))
    dist, idx = cKDTree(path.position(grid)).query(positions)
    return np.maximum.accumulate(grid[idx]), np.asarray(dist, dtype=float)


def path_deviation(path: CartesianPath, robot: Robot, trajectory: Trajectory) -> np.ndarray:
    """(M,) distance of the TCP (FK of the output joints) from the path [m], within 1 mm."""
    return _project(path, robot.fk_positions(trajectory.q))[1]


def plan_axis_limited(
    robot: Robot,
    path: CartesianPath,
    limits: Limits,
    settings: PlannerSettings | None = None,
    seed_q: np.ndarray | None = None,
    progress: Callable[[str, float], None] | None = None,
    *,
    joint_path: JointPath | None = None,
    tcp_acceleration: float = 2.0,
    bandwidth: float = CATCH_UP_BANDWIDTH,
) -> Plan:
    """The stand-in for the manufacturer's method (see the module): linear move, per-axis limits.

    Args:
        robot: the robot.
        path: the TCP path.
        limits: the TCP speed shapes the setpoints; the joint acceleration and velocity limits
            clip each axis; the rest is checked.
        settings: planner settings (``sample_time`` for the IK samples, ``output_dt``).
        seed_q: (n,) IK seed [rad] when ``joint_path`` is computed here.
        progress: optional callback ``progress(stage, fraction_done)``.
        joint_path: the IK solution to reuse; computed if ``None``.
        tcp_acceleration: TCP acceleration of the setpoints' start and stop ramps [m/s^2].
        bandwidth: ``w`` of each axis's catch-up [rad/s].

    Returns:
        The plan, ``method`` = :data:`STANDIN`; ``check`` holds the joint limits (up to the
        finite differences) and shows the TCP speed above the desired one.
    """
    settings = settings or PlannerSettings()
    if joint_path is None:
        joint_path = solve_joint_path(robot, path, limits, settings, seed_q, progress)
    reference = plan_linear(
        robot,
        path,
        limits,
        settings,
        joint_path=joint_path,
        tcp_acceleration=tcp_acceleration,
    )
    if progress is not None:
        progress(STANDIN, 0.0)
    timings = dict(reference.timings)
    clock = time.perf_counter()
    dt = settings.output_dt
    q = axis_limited_tracking(
        reference.trajectory.q, dt, limits.joint_acceleration, limits.joint_velocity, bandwidth
    )
    timings["axis_tracking"] = time.perf_counter() - clock
    clock = time.perf_counter()
    tcp = robot.fk_positions(q)
    s, _ = _project(path, tcp)
    t = np.arange(len(q)) * dt
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / dt
    v = np.append(speed, 0.0)
    traj = Trajectory.from_samples(t, s, v, tcp, q, robot.joint_names, dt)
    timings["output"] = timings.get("output", 0.0) + time.perf_counter() - clock
    clock = time.perf_counter()
    check = traj.check(limits, robot, tcp_positions=tcp)
    timings["check"] = time.perf_counter() - clock
    if progress is not None:
        progress(STANDIN, 1.0)
    return Plan(traj, joint_path, limits, None, check, timings, 0, STANDIN)
