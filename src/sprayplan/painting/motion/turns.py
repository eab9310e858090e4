"""Turns planned for the wrist: the gun's orientation off the part chosen along the IK.

Between two strokes, where the gun is off (from the end of one stroke's gun-on span, paint
past the outline included, to the start of the next one's), the gun's orientation is free:
only where it paints must its axis stay on the normal and the fan across the strokes. The
raster's turn (:mod:`..toolpath.raster`) blends the two strokes' orientations, continuing
their turn rates; on a curved part that can run the wrist through a singularity or out of
reach where every stroke is reachable (a horizontal cylinder painted across its axis, the
far ends of a sphere cap's strokes).

:func:`plan_turns` follows the IK along the program path, the way the planner does
(:func:`~sprayplan.kinematics.ik.solve_path`, from the job's seed, one configuration
branch), stroke by stroke and turn by turn. A turn whose IK fails, or whose smallest
singular value of the Jacobian falls below :data:`SIGMA_TURN`, gets the orientation of one
of a few candidates: the raster's, times a rotation ``exp(w(x) v)`` in the gun's frame,
``v`` a roll about the gun axis or a tilt about the fan's axes (:data:`CANDIDATES`), ``w`` a
plateau that is 0 with its first two derivatives at both ends of the free stretch (so the
pose, the turn rate and its derivative are unchanged where the gun leaves the part and comes
back) and 1 over its middle. The candidate kept is the one whose IK (the turn and the next
stroke, from the configuration the previous stroke ends in, within the joint limits) keeps
the largest smallest singular value, the smallest rotation among those above
:data:`SIGMA_TURN`.

With the job's collision model the turn must also keep every body at the cell's clearance
at the IK's samples (the gun may come down to the standoff only where it paints): an inside
corner's turn, run on past the fold, brings the wrist into the other leg. A turn that keeps
the wrist clear but collides is tried with its middle moved away from the part first, then
the orientations are, and the first few of them that keep the wrist clear but collide are
moved too (:data:`LIFTS`, each horizontally toward the robot's base, then back along the
mean of the gun axes where the gun leaves the part and comes back; by the same plateau, so
the path stays C2 where it joins the strokes); a lifted turn is longer, and every later
stroke's paint span moves along by that much. The run-in before the first stroke and the
run-out after the last are lifted the same way where the approach or the retract into them
collides. Turns already clear are left as they are (the same bits).

When no candidate gets through a turn because the next stroke cannot be reached from it,
the error names the stroke, not the turn, and the pose on it where the IK stops: a stroke
whose painted poses no configuration reaches (a sphere cap's lowest row, the gun on the
normal and the fan vertical, beyond painter6's wrist) cannot be painted in that direction.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from ...cell import CollisionModel
from ...cell.check import are_valid
from ...errors import IKError
from ...kinematics.ik import IKSettings, solve_path
from ...kinematics.ik_solver import solve_pose
from ...kinematics.path import CartesianPath
from ...kinematics.robot import Robot
from ..settings import Approach, GunTiming
from ..toolpath.raster import RasterPath, smoothstep
from .program import paint_past, program_path
from .turn_plan import TurnPlan

__all__ = ["CANDIDATES", "LIFTS", "SIGMA_TURN", "TurnPlan", "plan_turns"]

#: Smallest singular value of the TCP Jacobian a turn keeps at least, or is re-planned [-].
#: (The shipped panel's and door's turns keep 0.20 and 0.14.)
SIGMA_TURN = 0.05

#: Candidate rotations off the part, rotation vectors in the gun's frame (x the fan's long
#: axis, z the gun axis) [rad], the smallest first: rolls about the gun axis, tilts about
#: the fan's axes.
CANDIDATES: tuple[tuple[float, float, float], ...] = tuple(
    tuple(float(c) for c in np.radians(a) * np.asarray(axis, dtype=float))
    for a in (30.0, 60.0, 90.0)
    for sign in (1.0, -1.0)
    for axis in ((0, 0, sign), (sign, 0, 0), (0, sign, 0))
)

#: How far the middle of a turn is moved back from the part, the nearest first, when every
#: orientation that keeps the wrist clear brings the arm or the gun too near a body [m].
LIFTS = (0.05, 0.10, 0.15, 0.20)

_Z = np.array([0.0, 0.0, 1.0])  # the gun axis in the gun's frame
_STEP = 0.005  # m between IK samples (the planner's is the paint speed x sample time)
_EDGE = 0.3  # share of a free stretch at each end over which the rotation ramps in


def _plateau(x: np.ndarray) -> np.ndarray:
    """0 at 0 and 1 with two zero derivatives there, 1 on [_EDGE, 1 - _EDGE]."""
    return smoothstep(x / _EDGE) * smoothstep((1.0 - x) / _EDGE)


def _free_stretches(raster: RasterPath, gun: GunTiming) -> np.ndarray:
    """(n_strokes - 1, 2) raster arc lengths between two strokes where the gun is off [m]."""
    past = paint_past(gun, raster)
    spans = raster.paint_spans
    return np.column_stack([spans[:-1, 1] + past[:-1, 1], spans[1:, 0] - past[1:, 0]])


def _ik(robot, path: CartesianPath, q: np.ndarray, settings: IKSettings):
    """The planner's IK along ``path`` every :data:`_STEP` from ``q`` (raises :class:`IKError`)."""
    return solve_path(robot, path, path.sample(min(_STEP, path.length / 4)), q, settings)


def _solve(robot, path: CartesianPath, q: np.ndarray, settings: IKSettings):
    """:func:`_ik`'s ``(s, Q, sigma)``, or ``None`` where it fails."""
    try:
        jp = _ik(robot, path, q, settings)
    except IKError:
        return None
    return jp.s, jp.q, jp.min_sigma


@dataclass(frozen=True)
class _Shape:
    """One candidate for a turn: the next strokes' roll, the turn's tilt and its lift.

    Attributes:
        roll: rotation of the next stroke (and the rest) about the gun axis [rad]: 0 or
            +-pi (the same spray: the fan is symmetric).
        tilt: rotation vector of the turn's tilt in the gun's frame [rad], or ``None``.
        lift: how far the middle of the turn moves away from the part [m].
        to_robot: the lift's direction: horizontally toward the robot's base (``True``),
            or back along the gun axes.
    """

    roll: float = 0.0
    tilt: tuple[float, float, float] | None = None
    lift: float = 0.0
    to_robot: bool = True

    @property
    def degrees(self) -> float:
        """The angle the candidate turns the gun by [deg] (how far it is from the raster's)."""
        tilt = 0.0 if self.tilt is None else float(np.degrees(np.linalg.norm(self.tilt)))
        return abs(float(np.degrees(self.roll))) + tilt


@dataclass(frozen=True)
class _State:
    """The raster's changes so far: (N,) roll [rad], N tilts, (N, 3) position offsets [m]."""

    phi: np.ndarray
    tilt: Rotation
    shift: np.ndarray


@dataclass(frozen=True)
class _Tried:
    """A candidate's outcome: its IK over the window, and whether it is good enough.

    Attributes:
        shape: the candidate.
        state: the whole raster's changes with it.
        sigma: smallest singular value of the Jacobian over the turn [-].
        clear: every IK sample of the turn keeps the cell's clearance (gun-on rules where
            the previous stroke still paints).
        q_end: (n,) the configuration at the window's end [rad].
    """

    shape: _Shape
    state: _State
    sigma: float
    clear: bool
    q_end: np.ndarray

    @property
    def good(self) -> bool:
        """Clear of the singularity and of every body."""
        return self.clear and self.sigma >= SIGMA_TURN

    def better_than(self, other: _Tried | None) -> bool:
        """Clear before colliding, then the larger smallest singular value."""
        return other is None or (self.clear, self.sigma) > (other.clear, other.sigma)


@dataclass(frozen=True)
class _Window:
    """One turn and the stroke after it, as raster indices.

    Attributes:
        k0, k1: the window's first and last raster points (the previous stroke's last
            painting pose, the next stroke's last one).
        off: raster points of the free stretch (the gun off).
        after: raster points from the free stretch's end on.
        x: (len(off),) each free point's share of the stretch [-].
        back: (3,) unit vector away from the part: minus the mean of the gun axes where
            the stretch begins and ends.
        to_robot: (3,) unit vector from the middle of the stretch horizontally toward the
            robot's base (``back`` where the turn is right above or below it).
    """

    k0: int
    k1: int
    off: np.ndarray
    after: np.ndarray
    x: np.ndarray
    back: np.ndarray
    to_robot: np.ndarray


def _window(raster: RasterPath, free: np.ndarray, i: int) -> _Window:
    """The window of turn ``i`` (from stroke ``i + 1`` to stroke ``i + 2``)."""
    arc = raster.arc_length
    k0 = max(0, int(np.searchsorted(arc, free[i, 0])) - 1)
    last = len(free) - 1
    k1 = int(np.searchsorted(arc, free[i + 1, 0])) if i < last else len(arc) - 1
    off = np.flatnonzero((arc > free[i, 0]) & (arc < free[i, 1]))
    after = np.flatnonzero(arc >= free[i, 1])
    x = (arc[off] - free[i, 0]) / (free[i, 1] - free[i, 0])
    axes = raster.rotations[[k0, int(after[0]) if len(after) else k1]].as_matrix()[:, :, 2]
    back = -axes.sum(axis=0)
    norm = float(np.linalg.norm(back))
    back = back / norm if norm > 1e-9 else -axes[0]
    middle = raster.positions[int(off[len(off) // 2])] if len(off) else raster.positions[k0]
    home = _toward_base(middle)
    return _Window(k0, k1, off, after, x, back, back if home is None else home)


def _toward_base(p: np.ndarray) -> np.ndarray | None:
    """(3,) unit vector from ``p`` horizontally toward the robot's base (its frame's origin).

    ``None`` right above or below it.
    """
    home = np.array([-p[0], -p[1], 0.0])
    norm = float(np.linalg.norm(home))
    return home / norm if norm > 1e-9 else None


def _apply(raster: RasterPath, w: _Window, shape: _Shape, state: _State):
    """The window's path with ``shape`` applied on top of ``state``, and the new state.

    The roll ramps in over the free stretch and holds on the strokes after it; the tilt
    ``exp(w(x) v)`` and the lift ``w(x) lift back`` (``w`` the plateau) are 0 with their
    first two derivatives where the gun leaves the part and comes back.
    """
    phi, tilt, shift = state.phi, state.tilt, state.shift
    if shape.roll:
        phi = phi.copy()
        phi[w.off] += shape.roll * smoothstep(w.x)
        phi[w.after] += shape.roll
    if shape.tilt is not None:
        quat = tilt.as_quat()
        rv = _plateau(w.x)[:, None] * np.asarray(shape.tilt)
        quat[w.off] = (tilt[w.off] * Rotation.from_rotvec(rv)).as_quat()
        tilt = Rotation.from_quat(quat)
    if shape.lift:
        shift = shift.copy()
        away = w.to_robot if shape.to_robot else w.back
        shift[w.off] += shape.lift * _plateau(w.x)[:, None] * away
    new = _State(phi, tilt, shift)
    k = _window_points(w)
    rot = raster.rotations[k] * Rotation.from_rotvec(np.outer(phi[k], _Z)) * tilt[k]
    return CartesianPath(raster.positions[k] + shift[k], rot), new


def _window_points(w: _Window) -> np.ndarray:
    """Every other raster point of the window, both ends kept.

    The candidates' IK runs every :data:`_STEP` (5 mm), so the raster's 2 mm points are
    more than the path through them needs, and building that path is most of a candidate's
    cost.
    """
    return np.r_[np.arange(w.k0, w.k1, 2), w.k1]


@dataclass(frozen=True)
class _Miss:
    """A candidate whose IK does not get through its window.

    Attributes:
        on_stroke: it stops where the next stroke paints, beyond the turn (no tilt or lift
            of the turn changes that; only the stroke's own fan sign can).
    """

    on_stroke: bool


def _try(robot, raster, w, shape, state, q, settings, cm) -> _Tried | _Miss:
    """Follow the IK over the window with ``shape``."""
    path, new = _apply(raster, w, shape, state)
    chords = np.linalg.norm(np.diff(path.positions, axis=0), axis=1)
    w_arc = np.concatenate([[0.0], np.cumsum(chords)])
    k = _window_points(w)
    first_off = int(np.searchsorted(k, w.off[0])) if len(w.off) else 1
    back_on = int(np.searchsorted(k, w.after[0])) if len(w.after) else len(k) - 1
    s_off, s_on = w_arc[max(first_off - 1, 0)], w_arc[min(back_on, len(k) - 1)]
    try:
        jp = _ik(robot, path, q, settings)
    except IKError as exc:
        return _Miss(exc.arc_length > s_on)
    s, Q, sig = jp.s, jp.q, jp.min_sigma
    turn = s <= s_on  # a collision on the next stroke's painted poses is not the turn's
    clear = cm is None or bool(are_valid(cm, Q[turn], s[turn] <= s_off).all())
    return _Tried(shape, new, float(sig[turn].min()), clear, Q[-1])


def _shapes() -> list[_Shape]:
    """The orientation candidates, the smallest first: fan the other way round, tilts."""
    out = []
    for roll in (0.0, np.pi, -np.pi):
        for v in (None, *CANDIDATES):
            if roll or v is not None:
                out.append(_Shape(roll, v))
    return out


def _best(robot, raster, w, state, q, settings, cm, base: _Tried | _Miss) -> _Tried | None:
    """The first candidate clear of the singularity and of every body, else the best.

    A raster's turn that keeps the wrist clear but collides is lifted first; then the
    orientations (:func:`_shapes`), and the first few of those that keep the wrist clear
    but collide are lifted too (:data:`LIFTS`). Where the IK with a fan sign stops on the
    next stroke itself, that sign's tilts are not tried: they change only the turn.
    """
    best = base if isinstance(base, _Tried) else None
    stuck = {0.0} if isinstance(base, _Miss) and base.on_stroke else set()
    if best is not None and not best.clear and best.sigma >= SIGMA_TURN:
        got = _lifted(robot, raster, w, [best.shape], state, q, settings, cm, best)
        if got is not None and got.good:
            return got
        best = got if got is not None and got.better_than(best) else best
    colliding: list[_Shape] = []
    for shape in _shapes():
        if shape.tilt is not None and shape.roll in stuck:
            continue
        got = _try(robot, raster, w, shape, state, q, settings, cm)
        if isinstance(got, _Miss):
            if got.on_stroke and shape.tilt is None:
                stuck.add(shape.roll)
            continue
        if got.good:
            return got
        if got.better_than(best):
            best = got
        if not got.clear and got.sigma >= SIGMA_TURN and len(colliding) < 3:
            colliding.append(shape)
    return _lifted(robot, raster, w, colliding, state, q, settings, cm, best)


def _lifted(robot, raster, w, shapes, state, q, settings, cm, best) -> _Tried | None:
    """The first of ``shapes`` lifted (:data:`LIFTS`, both ways) that is good, else the best."""
    for lift in LIFTS:
        for to_robot in (True, False):
            for shape in shapes:
                lifted = dataclasses.replace(shape, lift=lift, to_robot=to_robot)
                got = _try(robot, raster, w, lifted, state, q, settings, cm)
                if isinstance(got, _Miss):
                    continue
                if got.good:
                    return got
                if got.better_than(best):
                    best = got
    return best


def plan_turns(
    robot: Robot,
    raster: RasterPath,
    gun: GunTiming,
    approach: Approach,
    seed_q: np.ndarray,
    settings: IKSettings | None = None,
    collision: CollisionModel | None = None,
) -> tuple[RasterPath, TurnPlan]:
    """The raster with each turn's orientation (and, if it must, its path) chosen for the arm.

    Args:
        robot: the robot, its TCP at the gun tip.
        raster: the joined strokes.
        gun: the gun's timing (how far past the outline it paints: not free there).
        approach: the approach (the program path the planner's IK starts along).
        seed_q: (n,) the IK seed of the program path's first point [rad].
        settings: IK settings.
        collision: the job's collision model; ``None``: turns are chosen for the wrist
            alone.

    Returns:
        ``(raster, plan)``: ``raster`` itself when every turn is clear of :data:`SIGMA_TURN`
        and of every body (or the IK does not get to it), otherwise a copy with the
        re-planned turns' orientations and positions.

    Raises:
        IKError: no candidate turn from a stroke gets the gun along the next one (the
            message names that stroke).
    """
    settings = settings or IKSettings()
    n_turns = raster.n_strokes - 1
    sigma, angle, lifted = np.full(n_turns, np.nan), np.zeros(n_turns), np.zeros(n_turns)
    free = _free_stretches(raster, gun)
    if n_turns < 1 or not np.all(free[:, 1] > free[:, 0]):
        return raster, TurnPlan(sigma, angle, lifted)
    given = raster
    raster, q, run_in = _lead(robot, raster, approach, gun, seed_q, settings, collision)
    if q is None:
        return given, TurnPlan(sigma, angle, lifted)  # the planner says where
    free = _free_stretches(raster, gun)
    n = len(raster.arc_length)
    state = _State(np.zeros(n), Rotation.identity(n), np.zeros((n, 3)))
    changed = False
    for i in range(n_turns):
        w = _window(raster, free, i)
        q_last, k_last = q, w.k0  # the last turn's start: the run-out's IK starts there
        base = _try(robot, raster, w, _Shape(), state, q, settings, collision)
        got = base if isinstance(base, _Tried) and base.good else None
        if got is None:
            got = _best(robot, raster, w, state, q, settings, collision, base)
        if got is None:
            raise _unreachable(robot, raster, gun, i, _apply(raster, w, _Shape(), state)[0], q,
                               settings)  # fmt: skip
        if got is not base:
            state, changed = got.state, True
        sigma[i], angle[i], lifted[i], q = got.sigma, got.shape.degrees, got.shape.lift, got.q_end
    if changed:
        raster = _changed(raster, state)
    start = float(raster.arc_length[k_last])  # (a lift before it moved its arc length too)
    raster, run_out = _tail(robot, raster, approach, gun, (start, q_last), settings, collision)
    plan = TurnPlan(sigma, angle, lifted, run_in, run_out)
    return raster, plan  # the given raster unless something moved


def _lead(
    robot, raster, approach, gun, seed_q, settings, cm
) -> tuple[RasterPath, np.ndarray | None, float]:
    """The raster with its run-in clear, and the configuration where stroke 1's gun goes off.

    The planner's IK from the seed along the approach and the first stroke. Where that
    brings the arm or the gun too near a body (an inside corner's first stroke runs in from
    past the fold), the run-in is moved away from the part (:func:`_end_lifts`), fully at
    the raster's start and not at all, with two zero derivatives, where the gun comes on.
    Returns ``(raster, q or None, lift [m])``: ``None`` where the IK does not get there
    (the planner says where).
    """
    on = float(raster.paint_spans[0, 0] - paint_past(gun, raster)[0, 0])
    k = np.flatnonzero(raster.arc_length < on)
    w = smoothstep((1.0 - raster.arc_length[k] / on) / _EDGE)
    first = None
    for lift, lifted in _end_lifts(raster, k, w, 0):
        got = _lead_ik(robot, lifted, approach, gun, seed_q, settings, cm)
        if got is None and not lift:
            return raster, None, 0.0  # out of reach, not in the way: nothing to lift for
        if got is None:
            continue
        if first is None:
            first = (lifted, got[0], lift)
        if got[1]:
            return lifted, got[0], lift
    return first if first is not None else (raster, None, 0.0)


def _tail(robot, raster, approach, gun, where, settings, cm) -> tuple[RasterPath, float]:
    """The raster with its run-out clear: :func:`_lead`'s mirror image.

    ``where`` is ``(s, q)``: a raster arc length before the last stroke where the IK is at
    configuration ``q`` (the last turn's start), from which the IK follows the program to
    its end. Returns ``(raster, lift [m])``: the raster itself when that is clear, or when
    no lift clears it (the planner's check then says where it collides).
    """
    if cm is None:
        return raster, 0.0
    off = float(raster.paint_spans[-1, 1] + paint_past(gun, raster)[-1, 1])
    k = np.flatnonzero(raster.arc_length > off)
    w = smoothstep((raster.arc_length[k] - off) / (raster.length - off) / _EDGE)
    for lift, lifted in _end_lifts(raster, k, w, -1):
        prog = program_path(lifted, approach)
        path = prog.path
        k0 = int(np.searchsorted(path.u_waypoints, where[0] + _u_offset(prog, lifted)))
        got = _solve(robot, CartesianPath(path.positions[k0:], path.rotations[k0:]), where[1],
                     settings)  # fmt: skip
        if got is None and not lift:
            return raster, 0.0  # out of reach, not in the way: the planner says where
        if got is None:
            continue
        s_tail = got[0] + float(path.s_of_u(np.array([path.u_waypoints[k0]]))[0])
        if bool(are_valid(cm, got[1], prog.gun_on(s_tail)).all()):
            return lifted, lift
    return raster, 0.0


def _end_lifts(raster: RasterPath, k: np.ndarray, w: np.ndarray, end: int):
    """``(0, raster)``, then ``(lift, raster with its points k moved off the part by it)``.

    ``w`` (len(k),) is the share of the lift at each point [-]; the directions are, for
    each of :data:`LIFTS`, horizontally toward the robot's base from raster point ``end``,
    then back along the gun axis there.
    """
    yield 0.0, raster
    n = len(raster.arc_length)
    back = -raster.rotations[end].as_matrix()[:, 2]
    home = _toward_base(raster.positions[end])
    ways = [back] if home is None else [home, back]
    for lift in LIFTS:
        for away in ways:
            shift = np.zeros((n, 3))
            shift[k] = lift * w[:, None] * away
            yield lift, _changed(raster, _State(np.zeros(n), Rotation.identity(n), shift))


def _lead_ik(robot, raster, approach, gun, seed_q, settings, cm):
    """``(q where stroke 1's gun goes off, clear)`` along the planner's IK, or ``None``."""
    free = _free_stretches(raster, gun)
    prog = program_path(raster, approach)
    path = prog.path
    s_first = float(path.s_of_u(np.array([free[0, 0] + _u_offset(prog, raster)]))[0])
    got = _solve(robot, _sub_path(path, s_first), np.asarray(seed_q, dtype=float), settings)
    if got is None:
        return None
    s, Q, _ = got
    clear = cm is None or bool(are_valid(cm, Q, prog.gun_on(s)).all())
    return Q[-1], clear


def _u_offset(prog, raster: RasterPath) -> float:
    """The program path's chord parameter at a raster point less its raster arc length [m].

    One constant from the first stroke's paint start on (the approach replaces the raster's
    start), so raster arc lengths there map onto the program path by adding it.
    """
    return float(prog.path.u_of_s(prog.spray_spans[:1, 0])[0]) - float(raster.paint_spans[0, 0])


def _changed(raster: RasterPath, state: _State) -> RasterPath:
    """The raster with the turns' changes: poses, and arc lengths where a turn was lifted."""
    rot = raster.rotations * Rotation.from_rotvec(np.outer(state.phi, _Z)) * state.tilt
    if not state.shift.any():
        return dataclasses.replace(raster, rotations=rot)
    positions = raster.positions + state.shift
    chords = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(chords)])
    # a lifted turn is longer: every later stroke starts that much further along
    grown = arc - raster.arc_length
    first = np.searchsorted(raster.arc_length, raster.paint_spans[:, 0])
    spans = raster.paint_spans + grown[first][:, None]
    return dataclasses.replace(
        raster, positions=positions, rotations=rot, arc_length=arc, paint_spans=spans
    )


def _sub_path(path: CartesianPath, s_end: float) -> CartesianPath:
    """The program path's start to arc length ``s_end``, through its own waypoints."""
    u_end = float(path.u_of_s(np.array([s_end]))[0])
    k = int(np.searchsorted(path.u_waypoints, u_end, side="right"))
    return CartesianPath(path.positions[:k], path.rotations[:k])


def _unreachable(robot, raster, gun, i, window, q, settings) -> IKError:
    """The error when no turn from stroke ``i + 1`` gets the gun along stroke ``i + 2``.

    Where the stroke itself cannot be painted (the IK along its painted poses alone fails
    with the fan either way round), the message names the pose on the stroke where it
    fails, and says when no configuration reaches that pose at all; otherwise the place in
    the window where the planner's IK stops.
    """
    stroke = _painted(raster, gun, i + 1)
    failures = []
    for roll in (0.0, np.pi):
        path = CartesianPath(stroke.positions, stroke.rotations * Rotation.from_rotvec(roll * _Z))
        try:
            _ik(robot, path, q, settings)
        except IKError as exc:
            failures.append((exc.arc_length, path, exc))
        else:
            break
    else:  # neither fan sign paints the stroke: say where it stops, the farther of the two
        s, path, exc = max(failures, key=lambda f: f[0])
        x, y, z = path.position(np.array([s]))[0]
        place = f"on stroke {i + 2} at ({x:.3f}, {y:.3f}, {z:.3f}) m"
        if not any(_reaches(robot, f[1], s, q, settings) for f in failures):
            place += (
                " (no configuration found puts the gun on the part's normal there with the fan "
                "across the strokes, either way round)"
            )
        return exc.at(f"IK failed {place}")
    place = f"IK failed on stroke {i + 2} (no orientation of the turn before it reaches it)"
    try:
        _ik(robot, window, q, settings)
    except IKError as exc:
        x, y, z = window.position(np.array([exc.arc_length]))[0]
        return exc.at(f"{place} at ({x:.3f}, {y:.3f}, {z:.3f}) m")
    return IKError(0, 0.0, 0, (0.0, 0.0), "reach", place=place)


def _painted(raster: RasterPath, gun: GunTiming, j: int) -> CartesianPath:
    """Stroke ``j + 1``'s poses where the gun paints (paint past the outline included)."""
    past = paint_past(gun, raster)
    lo, hi = raster.paint_spans[j, 0] - past[j, 0], raster.paint_spans[j, 1] + past[j, 1]
    k = np.flatnonzero((raster.arc_length >= lo) & (raster.arc_length <= hi))
    return CartesianPath(raster.positions[k], raster.rotations[k])


def _reaches(robot, path: CartesianPath, s: float, q, settings) -> bool:
    """Whether any configuration within the limits puts the TCP at ``path``'s pose at ``s``."""
    p, rot = path.pose(np.array([s]))
    try:
        solve_pose(robot, pin.SE3(rot.as_matrix()[0], p[0]), q, settings)
    except IKError:
        return False
    return True
