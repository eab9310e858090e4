"""The joint moves of a program: home to the path and back, joined in motion, in the cell.

Ruckig moves (time-optimal, jerk-limited) from ``home_q`` at rest to the clearance point in
front of the first stroke, arriving with the look-ahead trajectory's own velocity and
acceleration there, and back (:func:`_join`); where the joined output breaks a limit, the
moves are planned again with lower limits. Where a move collides, OMPL finds via points
around the obstacle and the move runs straight between them, each leg jerk-limited from rest
to rest (:func:`_joint_moves`); an end of the path already within an obstacle's clearance,
where no re-route can exist, is named (:class:`BlockedEnd`).

May import: :mod:`sprayplan.cell`, :mod:`sprayplan.planning`, :mod:`sprayplan.kinematics`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ...cell import ClearanceReport, CollisionModel, check_motion, reroute
from ...errors import PlanningError
from ...kinematics.robot import Robot
from ...planning.limits import Limits
from ...planning.results import PlannerSettings
from ...planning.trajectory import LimitCheck, Trajectory

__all__ = ["BlockedEnd"]

_RETRIES = 5  # joint moves re-planned with 10 % lower limits at most this often


@dataclass(frozen=True)
class BlockedEnd:
    """A clearance point of the path that is itself too close to a body.

    Attributes:
        where: ``"before the first stroke"`` or ``"after the last stroke"``.
        move: the joint move that ends or starts there (``"approach"``, ``"retract"``).
        tcp: (3,) the TCP there [m].
        body_a: the robot's shape closest to ``body_b``.
        body_b: the body within the clearance.
        distance_m: their distance [m].
        required_m: the distance that pair must keep [m].
    """

    where: str
    move: str
    tcp: tuple[float, float, float]
    body_a: str
    body_b: str
    distance_m: float
    required_m: float


def _blocked_ends(collision: CollisionModel, tr: Trajectory) -> tuple[BlockedEnd, ...]:
    """The path's end states (where the joint moves join it) that break the clearance."""
    out = []
    ends = (("before the first stroke", "approach", 0), ("after the last stroke", "retract", -1))
    for where, move, k in ends:
        q = tr.q[k]
        if collision.is_valid(q):
            continue
        gap = collision.padded_distances(q)
        pad = collision.padding[collision.pairs].sum(axis=1)
        margin = gap + pad - collision.required_off
        j = int(np.argmin(margin))
        a, b = collision.pair_labels(j)  # the robot's shape first
        p = tr.position[k]
        out.append(
            BlockedEnd(
                where,
                move,
                (float(p[0]), float(p[1]), float(p[2])),
                a,
                b,
                float(gap[j]),
                float(collision.required_off[j] - pad[j]),
            )
        )
    return tuple(out)


def _ruckig_move(
    q0: np.ndarray,
    qd0: np.ndarray,
    qdd0: np.ndarray,
    q1: np.ndarray,
    qd1: np.ndarray,
    qdd1: np.ndarray,
    limits: Limits,
    jerk: np.ndarray,
    scale: float,
    dt: float,
) -> np.ndarray:
    """Samples (N + 1, n) at ``k dt`` of Ruckig's time-optimal move, both ends included.

    The duration is a whole number of periods (Ruckig's discrete duration), so the last
    sample is exactly the target state.
    """
    from ruckig import DurationDiscretization, InputParameter, Result, Ruckig
    from ruckig import Trajectory as RuckigTrajectory

    n = len(q0)
    otg = Ruckig(n, dt)
    inp = InputParameter(n)
    inp.current_position, inp.current_velocity, inp.current_acceleration = q0, qd0, qdd0
    inp.target_position, inp.target_velocity, inp.target_acceleration = q1, qd1, qdd1
    inp.max_velocity = limits.joint_velocity * scale
    inp.max_acceleration = limits.joint_acceleration * scale
    inp.max_jerk = jerk * scale
    inp.duration_discretization = DurationDiscretization.Discrete
    out = RuckigTrajectory(n)
    result = otg.calculate(inp, out)
    if result not in (Result.Working, Result.Finished):
        raise PlanningError(f"the joint-space move could not be planned (Ruckig: {result.name})")
    steps = int(round(out.duration / dt))
    samples = np.empty((steps + 1, n))
    for k in range(steps + 1):
        samples[k] = out.at_time(min(k * dt, out.duration))[0]
    samples[-1] = q1
    return samples


def _line_moves(
    via: np.ndarray, limits: Limits, jerk: np.ndarray, scale: float, dt: float
) -> np.ndarray:
    """Samples (N + 1, n) along the straight joint segments through ``via`` (m, n).

    Each leg runs from rest to rest, time-optimal and jerk-limited along the leg (Ruckig on
    the leg's parameter, its limits the tightest of every joint's over its share of the leg),
    so every sample lies on the segment; the legs' ends are the via points exactly.
    """
    from ruckig import DurationDiscretization, InputParameter, Result, Ruckig
    from ruckig import Trajectory as RuckigTrajectory

    out = [via[:1]]
    for a, b in zip(via[:-1], via[1:], strict=True):
        d = np.abs(b - a)
        if d.max() <= 0.0:
            continue
        moving = d > 0
        otg = Ruckig(1, dt)
        inp = InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
        inp.max_velocity = [scale * float(np.min(limits.joint_velocity[moving] / d[moving]))]
        inp.max_acceleration = [
            scale * float(np.min(limits.joint_acceleration[moving] / d[moving]))
        ]
        inp.max_jerk = [scale * float(np.min(jerk[moving] / d[moving]))]
        inp.duration_discretization = DurationDiscretization.Discrete
        traj = RuckigTrajectory(1)
        if otg.calculate(inp, traj) not in (Result.Working, Result.Finished):
            raise PlanningError("a re-routed joint move could not be timed (Ruckig)")
        steps = int(round(traj.duration / dt))
        u = np.array([traj.at_time(min(k * dt, traj.duration))[0][0] for k in range(1, steps + 1)])
        u[-1] = 1.0
        out.append(a + np.clip(u, 0.0, 1.0)[:, None] * (b - a))
    return np.vstack(out)


def _state(traj: Trajectory, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return traj.q[k], traj.qd[k], traj.qdd[k]


def _position_excess(robot: Robot, q: np.ndarray) -> np.ndarray:
    below = np.maximum(robot.q_lower - q, 0.0).max(axis=0)
    above = np.maximum(q - robot.q_upper, 0.0).max(axis=0)
    return np.maximum(below, above)


@dataclass(frozen=True, eq=False)
class _Joining:
    """What the joint moves are joined to: the path's trajectory, home, the limits.

    ``k_in``, ``k_out``: the path samples at the clearance points, where the moves join it
    in motion; ``jerk``: (n,) the moves' jerk limit; ``dt``: the output period [s].
    """

    robot: Robot
    tr: Trajectory
    limits: Limits
    home: np.ndarray
    jerk: np.ndarray
    settings: PlannerSettings
    dt: float
    k_in: int
    k_out: int


@dataclass(frozen=True, eq=False)
class _Joined:
    """The whole program's samples (:func:`_join`).

    ``q``, ``s``: (M, n) joints and (M,) arc length; ``whole``: the trajectory; ``check``:
    its limit check (TCP speed on the path part); ``excess``: (n,) beyond the position
    limits; ``n_in``, ``n_path``: samples of the approach and of the path.
    """

    q: np.ndarray
    s: np.ndarray
    whole: Trajectory
    check: LimitCheck
    excess: np.ndarray
    n_in: int
    n_path: int


def _join(j: _Joining, via_in: np.ndarray | None, via_out: np.ndarray | None) -> _Joined:
    """The whole program's samples: the joint moves joined to the path, within every limit.

    Without via points the approach and the retract are Ruckig's time-optimal moves joining
    the path in motion at the clearance points (``k_in0``, ``k_out0``); with them, straight
    legs through the vias (:func:`_line_moves`) to the path's first sample and from its last,
    both at rest. Where the joined output breaks a limit, the moves are planned again with
    10 % lower limits, :data:`_RETRIES` times at most.

    """
    robot, tr, limits, home, jerk, settings, dt = (
        j.robot, j.tr, j.limits, j.home, j.jerk, j.settings, j.dt
    )  # fmt: skip
    k_in0, k_out0 = j.k_in, j.k_out
    zero = np.zeros(robot.n_joints)
    last_error = None
    k_in = k_in0 if via_in is None else 0
    k_out = k_out0 if via_out is None else len(tr.s) - 1
    for attempt in range(_RETRIES + 1):
        scale = settings.margin * 0.9**attempt
        if via_in is None:
            move_in = _ruckig_move(home, zero, zero, *_state(tr, k_in), limits, jerk, scale, dt)
        else:
            move_in = _line_moves(via_in, limits, jerk, scale, dt)
        if via_out is None:
            move_out = _ruckig_move(*_state(tr, k_out), home, zero, zero, limits, jerk, scale, dt)
        else:
            move_out = _line_moves(via_out, limits, jerk, scale, dt)
        # home is repeated at both ends: the finite-difference velocity is zero there, as
        # on a plan's own rest samples
        q = np.vstack(
            [move_in[:1], move_in[:-1], tr.q[k_in : k_out + 1], move_out[1:], move_out[-1:]]
        )
        n_in, n_path = len(move_in), k_out - k_in + 1
        s = np.concatenate(
            [
                np.full(n_in, tr.s[k_in]),
                tr.s[k_in : k_out + 1],
                np.full(len(move_out), tr.s[k_out]),
            ]
        )
        fk = robot.fk_positions(q)
        position = fk.copy()
        position[n_in : n_in + n_path] = tr.position[k_in : k_out + 1]
        t = np.arange(len(q)) * dt
        speed = np.linalg.norm(np.diff(fk, axis=0), axis=1) / dt
        v = np.append(speed, 0.0)
        v[n_in : n_in + n_path] = tr.v[k_in : k_out + 1]
        whole = Trajectory.from_samples(t, s, v, position, q, robot.joint_names, dt)
        check = whole.check(limits, robot, tcp_positions=fk)
        # the painting speed applies to the Cartesian part only
        path_speed = speed[n_in : n_in + n_path - 1].max() / limits.speed
        check = LimitCheck(
            check.joint_velocity,
            check.joint_acceleration,
            check.joint_jerk,
            float(path_speed),
            check.worst_time,
            check.joint_position,
        )
        excess = _position_excess(robot, q)
        last_error = check
        if check.ok() and excess.max() <= 0:
            break
    else:
        worst = last_error.worst if last_error is not None else float("nan")
        raise PlanningError(
            f"the joint moves to and from home break a limit where they join the path "
            f"(worst ratio {worst:.4f} after {_RETRIES} re-plans with lower limits)"
        )
    return _Joined(q, s, whole, check, excess, n_in, n_path)


@dataclass(frozen=True, eq=False)
class _Moves:
    """The joint moves joined to the path, checked in the cell (:func:`_joint_moves`)."""

    joined: _Joined
    report: ClearanceReport | None
    rerouted: tuple[str, ...]
    blocked: tuple


def _joint_moves(robot, prog, tr, limits, home, settings, collision, timings) -> _Moves:
    """Plan the joint moves; re-route those that collide (OMPL); check again, 3 rounds."""
    k_in = int(np.searchsorted(tr.s, prog.clearance_s[0], side="left"))
    k_out = int(np.searchsorted(tr.s, prog.clearance_s[1], side="right")) - 1
    if not 2 <= k_in < k_out <= len(tr.s) - 3:
        raise PlanningError("the program path is too short to join the joint moves to it")
    jerk = (
        limits.joint_jerk
        if limits.joint_jerk is not None
        else 2.0 * limits.joint_acceleration / settings.time_window
    )
    joining = _Joining(robot, tr, limits, home, jerk, settings, tr.dt, k_in, k_out)
    via_in = via_out = None  # via points of a re-routed approach / retract
    rerouted: list[str] = []
    report = None
    for _ in range(3):  # plan the joint moves; re-route those that collide; again
        jd = _join(joining, via_in, via_out)
        if collision is None:
            break
        clock_c = time.perf_counter()
        on = np.zeros(len(jd.q), dtype=bool)
        on[jd.n_in : jd.n_in + jd.n_path] = prog.gun_on(jd.s[jd.n_in : jd.n_in + jd.n_path])
        report = check_motion(collision, jd.q, on, jd.whole.t)
        timings["collision check"] = timings.get("collision check", 0.0) + (
            time.perf_counter() - clock_c
        )
        if report.collision_free:
            break
        first_path, last_path = jd.n_in, jd.n_in + jd.n_path - 1
        hit_in = via_in is None and any(o.first_index < first_path for o in report.offences)
        hit_out = via_out is None and any(o.last_index > last_path for o in report.offences)
        if not (hit_in or hit_out):
            break  # on the path (or a re-routed move still collides): reported as it is
        clock_c = time.perf_counter()
        lo, hi = robot.q_lower, robot.q_upper
        try:
            if hit_in:
                via_in = reroute(collision, home, tr.q[0], lo, hi)
                rerouted.append("approach")
            if hit_out:
                via_out = reroute(collision, tr.q[-1], home, lo, hi)
                rerouted.append("retract")
        except PlanningError:
            break  # no way round: the report stands
        finally:
            timings["re-route"] = timings.get("re-route", 0.0) + time.perf_counter() - clock_c
    blocked = ()
    if report is not None and not report.collision_free:
        blocked = _blocked_ends(collision, tr)
    return _Moves(jd, report, tuple(rerouted), blocked)
