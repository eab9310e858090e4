"""Can the robot reach each waypoint? Checked waypoint by waypoint, before the path is sampled.

The IK along the path (:mod:`sprayplan.kinematics.ik`) fails at the first sample it cannot solve and
names the waypoint nearest to it, which is often not the culprit: a waypoint far out of reach
bends the spline so that IK fails elsewhere, or is blamed on a singularity. Here every
waypoint is solved by itself first, so the error names the waypoint that cannot be reached
and says why:

* :func:`robot_reach` measures once how far the TCP gets from the base origin: a bound that
  no configuration exceeds (the sum of the link lengths) and an estimate of the true reach
  (the farthest TCP position over sampled configurations, climbed to a local maximum);
* :func:`check_waypoint_distances` refuses a waypoint beyond the bound, without IK: cheap
  enough for every scenario file (and what catches waypoints given in millimetres);
* :func:`check_waypoints` then solves the IK at each waypoint alone
  (:func:`sprayplan.kinematics.ik.solve_pose`, warm-started from the previous waypoint).

Waypoints are numbered from 0 as in the caller's list (the scenario file's
``path.waypoints``), repeated waypoints included: the same numbers as every other message.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import IKError
from .ik import IKSettings, solve_pose
from .path import CartesianPath
from .robot import Robot, reach_bound

__all__ = [
    "Reach",
    "WaypointUnreachable",
    "robot_reach",
    "reach_bound",
    "check_waypoint_distances",
    "check_waypoints",
    "out_of_reach_reason",
]

_SAMPLES = 2048  # configurations sampled for the reach estimate
_CLIMBED = 8  # farthest samples climbed to a local maximum
_CLIMB_STEPS = 40
_MM_FACTOR = 20.0  # a waypoint this many times beyond the reach looks like millimetres

_cache: weakref.WeakKeyDictionary[Robot, Reach] = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class Reach:
    """How far the TCP gets from the base origin.

    Attributes:
        estimate: the farthest TCP distance found over sampled configurations within the
            joint limits, each of the farthest climbed to a local maximum [m]; a lower bound
            of the true reach, what messages quote as "about".
        bound: the sum of the link lengths from the base to the TCP (plus the stroke of any
            prismatic joint) [m]; no configuration gets farther (``inf`` for an unbounded
            prismatic joint).
    """

    estimate: float
    bound: float


class WaypointUnreachable(IKError):
    """A waypoint cannot be reached by itself (found before the path is sampled).

    An :class:`~sprayplan.errors.IKError` with ``sample_index = -1`` (no sample: the
    waypoint itself) and ``arc_length`` the waypoint's arc length.

    Attributes:
        distance: the waypoint's distance from the base origin [m].
        reach: the robot's reach estimate [m] (:attr:`Reach.estimate`).
        reason: what is wrong, the message without the waypoint's number.
    """

    def __init__(
        self,
        waypoint_index: int,
        arc_length: float,
        residual: tuple[float, float],
        cause: str,
        joint: str | None,
        reason: str,
        distance: float,
        reach: float,
    ) -> None:
        super().__init__(-1, arc_length, waypoint_index, residual, cause, joint, reason)
        self.distance = distance
        self.reach = reach
        self.reason = reason
        where = f" (s = {arc_length:.4f} m)" if np.isfinite(arc_length) else ""
        self.args = (f"waypoint {waypoint_index}{where} {reason}",)


def robot_reach(robot: Robot) -> Reach:
    """The robot's :class:`Reach`, computed once per robot object (about 10 ms)."""
    cached = _cache.get(robot)
    if cached is not None:
        return cached
    lo = np.where(np.isfinite(robot.q_lower), robot.q_lower, -np.pi)
    hi = np.where(np.isfinite(robot.q_upper), robot.q_upper, np.pi)
    q = np.random.default_rng(0).uniform(lo, hi, size=(_SAMPLES, robot.n_joints))
    dist = np.linalg.norm(robot.fk_positions(q), axis=1)
    best = float(dist.max())
    data = robot.new_data()
    for q0 in q[np.argsort(dist)[-_CLIMBED:]]:
        best = max(best, _climb(robot, data, q0, lo, hi))
    bound = reach_bound(robot)
    reach = Reach(estimate=min(best, bound), bound=bound)
    _cache[robot] = reach
    return reach


def _climb(robot: Robot, data: pin.Data, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Gradient ascent of the TCP distance from ``q`` within the limits; the distance reached."""
    model, fid = robot.model, robot.tcp_frame_id
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    step = 0.1
    q = q.copy()
    pin.framesForwardKinematics(model, data, q)
    best = float(np.linalg.norm(data.oMf[fid].translation))
    for _ in range(_CLIMB_STEPS):
        J = pin.computeFrameJacobian(model, data, q, fid, world)[:3]
        p = data.oMf[fid].translation
        grad = J.T @ (p / max(np.linalg.norm(p), 1e-12))
        norm = float(np.linalg.norm(grad))
        if norm < 1e-9:
            break
        trial = np.clip(q + step * grad / norm, lo, hi)
        pin.framesForwardKinematics(model, data, trial)
        d = float(np.linalg.norm(data.oMf[fid].translation))
        if d > best:
            q, best = trial, d
        else:
            step *= 0.5
            pin.framesForwardKinematics(model, data, q)
    return best


def out_of_reach_reason(distance: float, reach: Reach) -> str:
    """The words for a waypoint ``distance`` [m] from the base, beyond the robot's reach."""
    text = (
        f"is out of reach: the robot reaches about {reach.estimate:.2f} m from its base, "
        f"the waypoint is {distance:.2f} m away"
    )
    if distance > _MM_FACTOR * reach.estimate and distance / 1000.0 <= reach.bound:
        text += " (did you mean metres? waypoints are in metres, in the robot's base frame)"
    return text


def check_waypoint_distances(
    robot: Robot,
    positions: np.ndarray,
    numbers: np.ndarray | None = None,
    arc_lengths: np.ndarray | None = None,
) -> None:
    """Refuse the first waypoint farther from the base than any configuration reaches.

    Args:
        robot: the robot.
        positions: (n, 3) waypoint positions in the base frame [m].
        numbers: (n,) the waypoints' numbers in the caller's list; ``0..n-1`` if ``None``.
        arc_lengths: (n,) their arc lengths along the path [m], for the error; nan if ``None``.

    Raises:
        WaypointUnreachable: a waypoint is beyond :func:`reach_bound` (``cause="reach"``).
    """
    P = np.asarray(positions, dtype=float)
    numbers = np.arange(len(P)) if numbers is None else np.asarray(numbers)
    s = np.full(len(P), np.nan) if arc_lengths is None else np.asarray(arc_lengths, dtype=float)
    dist = np.linalg.norm(P, axis=1)
    bound = reach_bound(robot)
    beyond = np.flatnonzero(dist > bound * (1 + 1e-9))
    if beyond.size == 0:
        return
    k = int(beyond[0])
    reach = robot_reach(robot)
    raise WaypointUnreachable(
        int(numbers[k]),
        float(s[k]),
        (float(dist[k] - reach.estimate), 0.0),
        "reach",
        None,
        out_of_reach_reason(float(dist[k]), reach),
        float(dist[k]),
        reach.estimate,
    )


def check_waypoints(
    robot: Robot,
    path: CartesianPath,
    seed_q: np.ndarray | None = None,
    settings: IKSettings | None = None,
) -> np.ndarray:
    """Solve the IK at every waypoint of ``path`` by itself, before the path is sampled.

    Args:
        robot: the robot (TCP frame at the gun tip).
        path: the path; its waypoints are solved in order, each warm-started from the
            previous one's solution (the first from ``seed_q``, or the robot's home).
        seed_q: (n,) IK seed for the first waypoint [rad].
        settings: IK settings (the defaults if ``None``).

    Returns:
        (k, n) joint positions [rad], one row per waypoint the path keeps.

    Raises:
        WaypointUnreachable: the first waypoint that cannot be reached: beyond the reach
            (``cause="reach"``, with the distance and the reach in the message), outside a
            joint's range (``cause="joint limit"``, ``joint`` names it) or, within reach, not
            with its orientation (``cause="reach"``). ``waypoint_index`` numbers the
            waypoint as in the caller's list.
    """
    numbers = path.waypoint_indices
    s_wp = path.s_of_u(path.u_waypoints)
    check_waypoint_distances(robot, path.positions, numbers, s_wp)
    q = robot.home if seed_q is None else np.asarray(seed_q, dtype=float)
    out = np.empty((len(path.positions), robot.n_joints))
    for k, (p, rot) in enumerate(zip(path.positions, path.rotations.as_matrix(), strict=True)):
        try:
            q = solve_pose(robot, pin.SE3(rot, p), q, settings)
        except IKError as exc:
            raise _unreachable(robot, exc, int(numbers[k]), float(s_wp[k]), p) from None
        out[k] = q
    return out


def _unreachable(
    robot: Robot, exc: IKError, number: int, s: float, position: np.ndarray
) -> WaypointUnreachable:
    distance = float(np.linalg.norm(position))
    reach = robot_reach(robot)
    if exc.cause == "joint limit":
        reason = f"is outside the range of {exc.joint}: the pose {_detail(exc)}"
    elif distance > reach.estimate:
        reason = out_of_reach_reason(distance, reach)
    else:
        reason = (
            f"cannot be reached with its orientation: it is {distance:.2f} m from the base, "
            f"within the robot's reach of about {reach.estimate:.2f} m, but the IK stops "
            f"{exc.residual[0] * 1e3:.3g} mm / {np.degrees(exc.residual[1]):.3g} deg short"
        )
    return WaypointUnreachable(
        number, s, exc.residual, exc.cause, exc.joint, reason, distance, reach.estimate
    )


def _detail(exc: IKError) -> str:
    """The detail of an IK error (``needs 180.00 deg, range [...] deg``), from its message."""
    text = str(exc)
    marker = f"cause: {exc.cause}" + (f" of {exc.joint}" if exc.joint else "")
    tail = text.split(marker, 1)[-1]
    parts = [p.strip() for p in tail.split(";") if p.strip()]
    return parts[-1] if len(parts) > 1 else "is outside the joint limits"
