"""A whole paint program: approach, strokes with gun events, U-turns, retract, one trajectory.

The program is planned in three pieces that join without a stop:

1. **Approach**, a joint-space move from ``home_q`` at rest, time-optimal and jerk-limited
   through Ruckig, to the *clearance point* in front of the first stroke (``clearance``
   along the gun axis from the stroke's start), arriving there in motion along the gun
   axis, with the very velocity and acceleration the look-ahead trajectory has there;
2. **The Cartesian program**, planned by the look-ahead (:func:`sprayplan.planning.planner.plan`)
   like any path: a short *lead-in* before the clearance point (where that trajectory
   starts from rest; the robot never runs it, the joint move joins past it), the straight
   move along the gun axis onto the path, a tangent blend of radius ``blend_radius`` into
   the first stroke's overspray, the strokes and U-turns of the
   :class:`~sprayplan.painting.toolpath.raster.RasterPath`, and the mirror image at the end;
3. **Retract**, a Ruckig move from the state at the last clearance point back to
   ``home_q`` at rest.

So the robot is at rest only at home. Where paint leaves the gun is known by arc length (the
raster's paint spans, over the part); the trigger is commanded earlier by the gun's
``on_delay`` and ``off_delay``. Every limit is checked on the whole output, joint moves
included (positions too); the TCP speed limit is the painting speed and applies to the
Cartesian part, where the gun can paint. Where the joined output breaks a limit at a
junction, the joint moves are re-planned with 10 % lower limits (a few times at most).

With a collision model (:mod:`sprayplan.cell`, built for a job by :mod:`.clearance`), the whole
output is checked against it, every sample and the motion between them. A joint move that
collides is re-routed: OMPL finds joint-space via points around the obstacle, and the move
runs straight between them, each leg jerk-limited from rest to rest (Ruckig, one degree of
freedom along the leg, so the robot stays on the segments OMPL validated); a re-routed
approach ends at rest at the start of the lead-in and the robot runs the lead-in (and, at the
end, the lead-out). A stroke or a U-turn that collides cannot be re-routed without changing
the paint: :meth:`Program.check_clearance` reports it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...cell import ClearanceReport, CollisionModel
from ...errors import AcceptanceError, IKError, LimitViolation
from ...kinematics.robot import Robot
from ...planning.limits import Limits
from ...planning.planner import plan
from ...planning.results import Plan, PlannerSettings
from ...planning.trajectory import LimitCheck, Trajectory
from ..settings import Approach, GunTiming
from ..toolpath.raster import RasterPath
from .joint_moves import BlockedEnd, _Joined, _joint_moves
from .program_path import ProgramPath, paint_past, program_path
from .surface_speed import SpeedProfile, SurfaceSpeed, surface_speed_profile
from .turn_plan import TurnPlan

__all__ = [
    "AT_SPEED_LEVEL",
    "GunEvent",
    "SlowDown",
    "ProgramSummary",
    "Program",
    "program_path",
    "plan_program",
    "share_at_speed",
    "paint_past",
]

AT_SPEED_LEVEL = 0.95
"""Gun-on length at or above this fraction of the set speed counts as "at speed"."""


@dataclass(frozen=True)
class GunEvent:
    """A trigger command.

    Attributes:
        time: when to command it [s] (``on_delay``/``off_delay`` before paint starts/stops).
        state: ``True`` for on, ``False`` for off.
        stroke: the stroke number (from 1).
        s: arc length along the program path where paint starts or stops [m].
    """

    time: float
    state: bool
    stroke: int
    s: float


@dataclass(frozen=True)
class SlowDown:
    """A stretch over the part where the gun runs below :data:`AT_SPEED_LEVEL` x the set speed.

    The set speed is :meth:`Program.set_speed`: the painting speed, or the speed set from the
    surface along the strokes.

    Attributes:
        stroke: stroke number (from 1).
        start: distance from the stroke's paint start to where it begins [m].
        end: distance from the stroke's paint start to where it ends [m].
        min_speed: the lowest speed there [m/s].
        position: (3,) TCP position at the lowest speed [m].
    """

    stroke: int
    start: float
    end: float
    min_speed: float
    position: tuple[float, float, float]


@dataclass(frozen=True)
class ProgramSummary:
    """The figures of a program a paint-shop programmer reads first.

    Attributes:
        strokes: number of strokes.
        painted_length: gun-on length [m].
        cycle_time: approach + painting + retract [s].
        approach_time, painting_time, retract_time: the three parts [s].
        gun_on_at_speed: share of the gun-on length at >= 95 % of the set speed (0-1).
        worst: limit name -> worst ratio (<= 1: holds).
        worst_joint: limit name -> joint with the worst ratio (``None`` for the TCP speed).
        slow_downs: where the gun slows down over the part (empty when it never does).
        planning_time: wall time of the planning [s].
        clearance: the collision check of the whole output, or ``None`` (none was made).
        rerouted: the joint moves re-routed around an obstacle.
        turns: what was re-planned of the raster's turns (:mod:`.turns`), or ``None``.
    """

    strokes: int
    painted_length: float
    cycle_time: float
    approach_time: float
    painting_time: float
    retract_time: float
    gun_on_at_speed: float
    worst: dict[str, float]
    worst_joint: dict[str, str | None]
    slow_downs: tuple[SlowDown, ...]
    planning_time: float
    clearance: ClearanceReport | None = None
    rerouted: tuple[str, ...] = ()
    turns: TurnPlan | None = None

    def table(self) -> str:
        """The figures as a plain-text table (units in the row labels)."""
        rows = [
            ("strokes", f"{self.strokes}"),
            ("painted length [m]", f"{self.painted_length:.3f}"),
            ("cycle time [s]", f"{self.cycle_time:.3f}"),
            (
                "  approach / painting / retract [s]",
                f"{self.approach_time:.3f} / {self.painting_time:.3f} / {self.retract_time:.3f}",
            ),
            ("gun-on length at >= 95 % speed [%]", f"{100 * self.gun_on_at_speed:.1f}"),
            ("planning time [s]", f"{self.planning_time:.2f}"),
        ]
        width = max(len(r[0]) for r in rows)
        lines = [f"{label:<{width}}  {value}" for label, value in rows]
        lines += ["", f"{'limit':<20}{'worst ratio [-]':>16}  {'holds':<6}joint"]
        for key, ratio in self.worst.items():
            holds = "yes" if ratio <= 1.0 + 1e-9 else "NO"
            joint = self.worst_joint.get(key) or "-"
            lines.append(f"{key.replace('_', ' '):<20}{ratio:>16.4f}  {holds:<6}{joint}")
        lines.append("(joint limits on the whole program; TCP speed where the gun can paint)")
        if self.slow_downs:
            lines += ["", "slow-downs where the gun paints (below 95 % of the set speed):"]
            for d in self.slow_downs:
                x, y, z = d.position
                lines.append(
                    f"  stroke {d.stroke}: {d.start:.3f}-{d.end:.3f} m from its paint start, "
                    f"down to {d.min_speed:.3f} m/s at ({x:.3f}, {y:.3f}, {z:.3f}) m"
                )
        else:
            lines += ["", "no slow-down over the part: the gun runs at speed wherever it paints"]
        c = self.clearance
        if c is not None:
            lines.append("")
            where = ""
            if c.closest is not None:
                k = c.closest
                where = f": {k.body_a} to {k.body_b} at t = {k.time:.3f} s"
            state = "collision free" if c.collision_free else "COLLISION"
            lines.append(f"clearance: {state}; least {c.min_clearance_m * 1000:.1f} mm{where}")
            lines.append("(every output sample and the motion between them; while it paints, the")
            lines.append(
                " gun keeps cell.painting_clearance from the part (default 0: no contact))"
            )
            if self.rerouted:
                lines.append(f"re-routed around the cell: {', '.join(self.rerouted)}")
        moved = None if self.turns is None else self.turns.moved()
        if moved is not None:
            lines.append(f"turns re-planned for the arm: {moved}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready figures (the keys of ``--json``)."""
        return {
            "cycle_time_s": self.cycle_time,
            "approach_time_s": self.approach_time,
            "painting_time_s": self.painting_time,
            "retract_time_s": self.retract_time,
            "strokes": self.strokes,
            "painted_length_m": self.painted_length,
            "gun_on_at_speed": self.gun_on_at_speed,
            "worst": dict(self.worst),
            "worst_joint": dict(self.worst_joint),
            "slow_downs": [
                {
                    "stroke": d.stroke,
                    "from_m": d.start,
                    "to_m": d.end,
                    "min_speed_m_s": d.min_speed,
                    "position_m": list(d.position),
                }
                for d in self.slow_downs
            ],
            "planning_time_s": self.planning_time,
            **self._clearance_dict(),
            "turns_replanned": None if self.turns is None else self.turns.to_dict(),
        }

    def _clearance_dict(self) -> dict[str, object]:
        c = self.clearance
        if c is None:
            return {}
        closest = None
        if c.closest is not None:
            closest = {"bodies": [c.closest.body_a, c.closest.body_b], "t": c.closest.time}
        return {
            "collision_free": c.collision_free,
            "min_clearance_m": c.min_clearance_m,
            "closest": closest,
            "rerouted_moves": len(self.rerouted),
        }


@dataclass(frozen=True, eq=False)
class Program:
    """A planned paint program.

    Attributes:
        trajectory: the whole program at ``output_dt``, from home at rest to home at rest. Its
            ``s`` is the arc length along the program path (constant during the joint moves,
            at the clearance point they join), ``position`` the TCP position by forward
            kinematics during the joint moves and on the path elsewhere.
        gun: (M,) 1 where paint leaves the gun, else 0.
        stroke: (M,) stroke number (from 1) on the strokes, 0 elsewhere.
        trigger: the trigger commands, in time order.
        spray_spans: (n, 2) arc lengths where paint leaves the gun, per stroke [m].
        spray_times: (n, 2) times paint starts and stops, per stroke [s].
        program_path: the Cartesian part (:class:`ProgramPath`).
        path_plan: the look-ahead plan of the Cartesian part.
        limits: the limits planned for.
        check: worst ratio to every limit over the whole output (TCP speed on the path part).
        position_excess: (n,) how far the joints go beyond their position limits [rad or m]
            (0 inside).
        segments: ``approach``, ``path``, ``retract`` -> (first, last) output sample index.
        timings: planning time per stage [s].
        clearance: the collision check of the whole output (``None``: no collision model).
        rerouted: the joint moves re-routed around an obstacle (``"approach"``,
            ``"retract"``).
        surface_speed: the footprint's speed along the gun-on spans the TCP speed was capped
            by (:mod:`.surface_speed`), or ``None``.
        turns: what :func:`.turns.plan_turns` did to the raster's turns, or ``None`` (a
            program planned without it).
    """

    trajectory: Trajectory
    gun: np.ndarray
    stroke: np.ndarray
    trigger: tuple[GunEvent, ...]
    spray_spans: np.ndarray
    spray_times: np.ndarray
    program_path: ProgramPath
    path_plan: Plan
    limits: Limits
    check: LimitCheck
    position_excess: np.ndarray
    segments: dict[str, tuple[int, int]]
    timings: dict[str, float] = field(default_factory=dict)
    clearance: ClearanceReport | None = None
    rerouted: tuple[str, ...] = ()
    surface_speed: SpeedProfile | None = None
    blocked_ends: tuple[BlockedEnd, ...] = ()
    turns: TurnPlan | None = None

    def check_clearance(self) -> None:
        """Raise :class:`AcceptanceError` (exit 3) when the program hits or grazes something.

        The message names the segment (the stroke, or the joint move), where the TCP is,
        when, and the two bodies. Where a clearance point of the path (the end of the
        approach, the start of the retract) is itself within the clearance of a body, the
        message says that instead: no re-route of that move can exist.
        """
        rep = self.clearance
        if rep is None or rep.collision_free:
            return
        if self.blocked_ends:
            b = self.blocked_ends[0]
            p = b.tcp
            raise AcceptanceError(
                "clearance",
                b.distance_m,
                b.required_m,
                f"the clearance point {b.where} (TCP at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) "
                f"m) is within the clearance of {b.body_b}: {b.body_a} "
                + (
                    f"is {b.distance_m * 1000:.1f} mm from it"
                    if b.distance_m >= 0
                    else f"overlaps it by {-b.distance_m * 1000:.1f} mm"
                )
                + f", {b.required_m * 1000:.0f} mm required, "
                f"so no re-route of the {b.move} can exist; move {b.body_b} or change "
                "approach.clearance",
            )
        o = min(rep.offences, key=lambda o: o.distance_m - o.required_m)
        k = o.first_index
        seg = next(n for n, (a, b) in self.segments.items() if a <= k <= b)
        if self.stroke[k] > 0:
            where = f"stroke {self.stroke[k]}"
        elif seg == "path":  # off the strokes on the path: a turn, the lead-in or -out
            after = self.stroke[: k + 1][self.stroke[: k + 1] > 0]
            where = f"the turn after stroke {after[-1]}" if len(after) else "the lead-in"
        else:
            where = f"the {seg}"  # the approach or the retract
        p = self.trajectory.position[k]
        raise AcceptanceError(
            "clearance",
            o.distance_m,
            o.required_m,
            f"collision on {where} at t = {o.t_start:.3f} s, TCP at ({p[0]:.3f}, {p[1]:.3f}, "
            f"{p[2]:.3f}) m: {o.body_a} and {o.body_b} {o.distance_m * 1000:.1f} mm apart, "
            f"{o.required_m * 1000:.0f} mm required"
            + (" (between two samples)" if o.between_samples else ""),
        )

    def summary(self) -> ProgramSummary:
        """The program's figures."""
        tr = self.trajectory
        worst, who = self.check.by_limit(tr.joint_names)
        a0, a1 = self.segments["approach"]
        r0, r1 = self.segments["retract"]
        painted = float(np.sum(self.spray_spans[:, 1] - self.spray_spans[:, 0]))
        speed = self.set_speed()
        share = share_at_speed(tr.s, tr.v, self.gun.astype(bool), speed)
        return ProgramSummary(
            strokes=len(self.spray_spans),
            painted_length=painted,
            cycle_time=tr.duration,
            approach_time=float(tr.t[a1] - tr.t[a0]),
            painting_time=float(tr.t[r0] - tr.t[a1]),
            retract_time=float(tr.t[r1] - tr.t[r0]),
            gun_on_at_speed=share,
            worst=worst,
            worst_joint=who,
            slow_downs=self._slow_downs(speed),
            planning_time=float(sum(self.timings.values())),
            clearance=self.clearance,
            rerouted=self.rerouted,
            turns=self.turns,
        )

    def set_speed(self) -> np.ndarray:
        """(M,) the TCP speed the program asks for at each output sample [m/s].

        The painting speed (``limits.speed``), times the factor of the speed set from the
        surface (:attr:`surface_speed`) where there is one: what a slow-down is measured by.
        """
        tr, speed = self.trajectory, self.limits.speed
        if self.surface_speed is None:
            return np.full(len(tr.s), speed)
        return self.surface_speed.cap(speed)(tr.s)

    def _slow_downs(self, speed: np.ndarray) -> tuple[SlowDown, ...]:
        """The stretches below :data:`AT_SPEED_LEVEL` x ``speed`` (:meth:`set_speed`)."""
        tr = self.trajectory
        slow = self.gun.astype(bool) & (tr.v < AT_SPEED_LEVEL * speed)
        out = []
        k = 0
        while k < len(slow):
            if not slow[k]:
                k += 1
                continue
            j = k
            while j + 1 < len(slow) and slow[j + 1]:
                j += 1
            n = int(self.stroke[k])
            start = self.spray_spans[n - 1, 0] if n >= 1 else 0.0
            low = k + int(np.argmin(tr.v[k : j + 1]))
            out.append(
                SlowDown(
                    stroke=n,
                    start=float(tr.s[k] - start),
                    end=float(tr.s[j] - start),
                    min_speed=float(tr.v[low]),
                    position=tuple(float(x) for x in tr.position[low]),
                )
            )
            k = j + 1
        return tuple(out)

    def violation(self, tolerance: float = 1e-9) -> LimitViolation | None:
        """The worst limit the output breaks, as a :class:`~sprayplan.errors.LimitViolation`.

        The same rules as :meth:`sprayplan.planning.results.Plan.violation` (positions included),
        on the whole program's check.
        """
        whole = Plan(
            self.trajectory,
            self.path_plan.joint_path,
            self.limits,
            None,
            self.check,
            {},
            0,
            "program",
        )
        return whole.violation(tolerance)

    def extra_columns(self) -> dict[str, np.ndarray]:
        """The CSV's extra columns: ``gun`` and ``stroke``."""
        return {"gun": self.gun.astype(int), "stroke": self.stroke.astype(int)}


def plan_program(
    robot: Robot,
    raster: RasterPath,
    limits: Limits,
    settings: PlannerSettings | None = None,
    *,
    home_q: np.ndarray | None = None,
    seed_q: np.ndarray | None = None,
    approach: Approach | None = None,
    gun: GunTiming | None = None,
    progress: Callable[[str, float], None] | None = None,
    collision: CollisionModel | None = None,
    speed_cap: Callable[[np.ndarray], np.ndarray] | None = None,
    surface_speed: SurfaceSpeed | None = None,
) -> Program:
    """Plan a whole paint program, from ``home_q`` at rest back to it.

    Args:
        robot: the robot, its TCP frame at the gun tip.
        raster: the joined strokes (:func:`~sprayplan.painting.toolpath.raster.join_strokes`).
        limits: TCP (painting) speed and joint limits.
        settings: planner settings.
        home_q: (n,) where the program starts and ends [rad]; the robot's home if ``None``.
        seed_q: (n,) IK seed for the first point of the Cartesian part [rad]; ``home_q`` if
            ``None``.
        approach: clearance, lead-in, blend.
        gun: trigger lead and lag.
        progress: optional callback ``progress(stage, fraction_done)``.
        collision: the robot in its cell
            (:func:`~sprayplan.painting.motion.clearance.collision_model`):
            the output is checked against it and the joint moves re-routed where they
            collide; ``None``: no collision check.
        speed_cap: a TCP speed cap along the program path, ``speed_cap(s)`` [m/s] at arc
            lengths ``s`` [m] (a film's speed profile, :mod:`.tuning`); ``None``: the
            painting speed everywhere.
        surface_speed: set the TCP speed along the gun-on spans from the surface, so that
            the footprint moves at one speed (:func:`.surface_speed.surface_speed_profile`,
            at most the painting speed); with ``speed_cap`` too, the lower of the two caps;
            ``None``: no such cap.

    Returns:
        The program, every limit checked on its output (and its clearance, with a
        collision model).

    Raises:
        IKError: a point of the program cannot be reached (``waypoint_index`` is then the
            index of the nearest program point; the message names the stroke).
        PlanningError: the limits cannot all be met.
    """
    settings = settings or PlannerSettings()
    approach = approach or Approach()
    gun = gun or GunTiming()
    home = robot.home if home_q is None else np.asarray(home_q, dtype=float)
    seed = home if seed_q is None else np.asarray(seed_q, dtype=float)
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    prog, profile, speed_cap = _path_and_caps(raster, approach, gun, limits, surface_speed,
                                              speed_cap)  # fmt: skip
    timings["program path"] = time.perf_counter() - clock
    path_plan = _plan_path(robot, prog, limits, settings, seed, progress, speed_cap)
    timings.update({f"path: {k}": v for k, v in path_plan.timings.items()})

    clock = time.perf_counter()
    moves = _joint_moves(robot, prog, path_plan.trajectory, limits, home, settings, collision,
                         timings)  # fmt: skip
    spent = timings.get("collision check", 0.0) + timings.get("re-route", 0.0)
    timings["joint moves"] = time.perf_counter() - clock - spent
    jd = moves.joined
    q, n_in, n_path = jd.q, jd.n_in, jd.n_path
    segments = {
        "approach": (0, n_in),
        "path": (n_in, n_in + n_path - 1),
        "retract": (n_in + n_path - 1, len(q) - 1),
    }
    gp = _gun_events(prog, jd, gun)
    return Program(
        trajectory=jd.whole,
        gun=gp.on.astype(int),
        stroke=gp.stroke,
        trigger=gp.events,
        spray_spans=prog.spray_spans,
        spray_times=gp.spray_times,
        program_path=prog,
        path_plan=path_plan,
        limits=limits,
        check=jd.check,
        position_excess=jd.excess,
        segments=segments,
        timings=timings,
        clearance=moves.report,
        rerouted=moves.rerouted,
        surface_speed=profile,
        blocked_ends=moves.blocked,
    )


def _path_and_caps(raster, approach, gun, limits, surface_speed, speed_cap):
    """The program path (gun-on spans past the outline where asked) and its speed caps.

    Returns ``(program path, surface speed profile or None, the speed cap or None)``.
    """
    prog = program_path(raster, approach)
    if gun.extend > 0.0:  # paint past the outline along each stroke
        past = paint_past(gun, raster)
        spans = prog.spray_spans + np.column_stack([-past[:, 0], past[:, 1]])
        prog = dataclasses.replace(prog, spray_spans=spans)
    profile = None
    if surface_speed is not None:  # the footprint held at one speed along the strokes
        profile = surface_speed_profile(prog, raster.brush.standoff, surface_speed)
        speed_cap = _lower(speed_cap, profile.cap(limits.speed))
    return prog, profile, speed_cap


def _plan_path(robot, prog, limits, settings, seed, progress, speed_cap) -> Plan:
    """The look-ahead plan of the Cartesian part; an IK failure named by its stroke or turn."""
    try:
        return plan(robot, prog.path, limits, settings, seed, progress, speed_cap=speed_cap)
    except IKError as exc:
        raise exc.at(f"IK failed {_place(prog, exc.arc_length)}") from None


@dataclass(frozen=True, eq=False)
class _GunPlan:
    """The gun over the program (:func:`_gun_events`).

    ``on`` (M,): where paint leaves the gun; ``stroke`` (M,): each sample's stroke;
    ``spray_times`` (n, 2) [s]: each stroke's paint start and stop; ``events``: the triggers.
    """

    on: np.ndarray
    stroke: np.ndarray
    spray_times: np.ndarray
    events: tuple[GunEvent, ...]


def _gun_events(prog: ProgramPath, jd: _Joined, gun: GunTiming) -> _GunPlan:
    """Where paint leaves the gun, the stroke of each sample, the spray times, the triggers."""
    q, s, t, n_in, n_path = jd.q, jd.s, jd.whole.t, jd.n_in, jd.n_path
    on = np.zeros(len(q), dtype=bool)
    on[n_in : n_in + n_path] = prog.gun_on(s[n_in : n_in + n_path])
    stroke = np.zeros(len(q), dtype=int)
    # stroke number of each path sample: that of the program point at or before it
    chord_u = prog.path.u_of_s(np.clip(s[n_in : n_in + n_path], 0.0, prog.path.length))
    idx = np.clip(np.searchsorted(prog.path.u_waypoints, chord_u, side="right") - 1, 0, None)
    stroke[n_in : n_in + n_path] = prog.stroke[idx]
    t_path, s_path = t[n_in : n_in + n_path], s[n_in : n_in + n_path]
    spray_times = np.column_stack(
        [
            _time_at(t_path, s_path, prog.spray_spans[:, 0]),
            _time_at(t_path, s_path, prog.spray_spans[:, 1]),
        ]
    )
    events = []
    for i, ((s0, s1), (t0, t1)) in enumerate(zip(prog.spray_spans, spray_times, strict=True)):
        events.append(GunEvent(float(t0 - gun.on_delay), True, i + 1, float(s0)))
        events.append(GunEvent(float(t1 - gun.off_delay), False, i + 1, float(s1)))
    return _GunPlan(on, stroke, spray_times, tuple(sorted(events, key=lambda e: e.time)))


def _lower(
    a: Callable[[np.ndarray], np.ndarray] | None, b: Callable[[np.ndarray], np.ndarray]
) -> Callable[[np.ndarray], np.ndarray]:
    """The lower of two speed caps along the path (``b`` alone if ``a`` is ``None``)."""
    if a is None:
        return b
    return lambda s: np.minimum(a(s), b(s))


def _place(prog: ProgramPath, s: float) -> str:
    """Where arc length ``s`` of the program path is, in the user's words, with the point."""
    u = float(prog.path.u_of_s(np.array([min(max(s, 0.0), prog.path.length)]))[0])
    k = int(np.clip(np.searchsorted(prog.path.u_waypoints, u, side="right") - 1, 0, None))
    x, y, z = prog.path.position(np.array([s]))[0]
    labels = prog.stroke
    n = int(labels[k])
    if n > 0:
        what = f"on stroke {n}"
    else:
        before = labels[: k + 1][labels[: k + 1] > 0]
        after = labels[k:][labels[k:] > 0]
        if not len(before):
            what = f"on the approach to stroke {int(after[0]) if len(after) else 1}"
        elif not len(after):
            what = f"on the retract from stroke {int(before[-1])}"
        else:
            what = f"in the turn from stroke {int(before[-1])} to stroke {int(after[0])}"
    return f"{what} at ({x:.3f}, {y:.3f}, {z:.3f}) m"


def share_at_speed(
    s: np.ndarray, v: np.ndarray, on: np.ndarray, speed: float | np.ndarray
) -> float:
    """Share (0-1) of the gun-on length travelled at >= :data:`AT_SPEED_LEVEL` x ``speed``.

    Args:
        s: (M,) arc length [m].
        v: (M,) speed [m/s].
        on: (M,) bool, paint leaves the gun.
        speed: the set speed [m/s], one for all, or (M,) at each sample.
    """
    ds = np.diff(s)
    both = on[1:] & on[:-1]
    set_speed = np.broadcast_to(np.asarray(speed, dtype=float), np.shape(v))
    fast = 0.5 * (v[1:] + v[:-1]) >= AT_SPEED_LEVEL * 0.5 * (set_speed[1:] + set_speed[:-1])
    total = float(ds[both].sum())
    return float(ds[both & fast].sum() / total) if total > 0 else 0.0


def _time_at(t: np.ndarray, s: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Times at which the (non-decreasing) arc length ``s(t)`` first reaches ``targets``."""
    k = np.clip(np.searchsorted(s, targets, side="left"), 1, len(s) - 1)
    s0, s1 = s[k - 1], s[k]
    w = np.where(s1 > s0, (targets - s0) / np.where(s1 > s0, s1 - s0, 1.0), 0.0)
    return t[k - 1] + np.clip(w, 0.0, 1.0) * (t[k] - t[k - 1])
