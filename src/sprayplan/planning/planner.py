"""plan(): the look-ahead planner, composed from its stages, with a final verified output.

The data flow, one function per stage (each callable and inspectable on its own):

1. ``path.sample(ds)`` with ``ds = speed * sample_time`` (Eq. 1) and :func:`ik.solve_path`;
2. :func:`speed_limits`: constant-speed accelerations and per-joint minimum times
   (Eqs. 2-4), the joint velocity cap and the curvature cap, as a bound on ``x = v^2``;
3. :func:`lookahead_profile`: significant points and the forward and backward passes
   (Eqs. 5-8; solved exactly in the phase plane by default, the paper's rule on request);
4. :func:`space_filter`: the centred moving average over samples;
5. :func:`time_profile`: conversion to time (Eqs. 9-10), resampling at ``output_dt`` and the
   causal moving average in time, sized to honour the jerk limit;
6. :func:`build_trajectory`: joint positions at the output times from a C4 (quintic) spline
   of ``q`` over ``s``, derivatives by finite differences.

The filters can push a joint past its limit, so :func:`plan` checks the dense output and,
where a ratio exceeds 1, lowers the speed cap around the offending arc lengths and reruns
stages 3-6, until every limit holds (:class:`PlanningError` otherwise). A jerk violation
that persists past five rounds also widens the time filter by 20 % a round (four times at
most): a local slow-down makes new ramps whose jerk the same filter cannot bound.

Decisions beyond ``ALGORITHM.md`` (measured on the paper's experiment, see the README):

* the space filter averages ``x = v^2`` instead of ``v``: a constant-acceleration ramp is
  linear in ``x``, so the centred average leaves the start and stop ramps exact instead of
  distorting their square-root shape;
* the causal time filter is applied to ``s(t)``; it is the same filter on ``v(t)`` (the
  average commutes with differencing) and keeps the end exactly at the path's end;
* the significant points (step 6) are computed and kept in :class:`SpeedStages`, but the
  exact passes need no subsampling to be cheap: they walk only the ramps, from the samples
  where the cap rises (or falls) faster than the joints allow, that is from the local minima
  the paper starts from (2.6 ms for both passes over the paper's 2292 samples in Python, all
  refinement rounds included; 0.12 ms compiled).

Where the IK backend setting asks for them or they pay (:mod:`sprayplan.kernels.compiled`),
stages 2-6 and the checks run compiled kernels (:mod:`sprayplan.kernels.plan_kernel`) that
repeat the NumPy code's arithmetic: the same bits, the stages after IK in 3.2 instead of
11-13 ms on the paper's path. A single plan in a fresh process runs NumPy. The choice is made
once, where a plan starts (:func:`.stages.use`), and the chosen stages (:mod:`.stages`) are
passed down to every stage function and to the path.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import BSpline

from ..errors import PlanningError, ScenarioError
from ..kinematics.ik import JointPath, refine_joint_path, solve_path, tcp_positions
from ..kinematics.path import CartesianPath
from ..kinematics.robot import Robot
from . import filters, lookahead, timing
from .limits import Limits
from .refinement import (  # noqa: F401  (_tighten: the warm-up and the kernels' tests)
    _hold_end_speeds,
    _required_scale,
    _tcp_speed_scale,
    _tighten,
)
from .results import Method, Plan, PlannerSettings, SpeedLimits, SpeedStages
from .stages import NumpyStages, current
from .stages import use as use_stages
from .trajectory import Trajectory

__all__ = [
    "speed_limits",
    "lookahead_profile",
    "space_filter",
    "time_profile",
    "build_trajectory",
    "plan",
    "plan_joint_path",
    "solve_joint_path",
]


class _timed:
    """``with _timed(timings, stage):`` adds the block's wall time to ``timings[stage]`` [s]."""

    __slots__ = ("timings", "stage", "start")

    def __init__(self, timings: dict[str, float], stage: str) -> None:
        self.timings, self.stage = timings, stage

    def __enter__(self) -> None:
        self.start = time.perf_counter()

    def __exit__(self, *exc: object) -> None:
        elapsed = time.perf_counter() - self.start
        self.timings[self.stage] = self.timings.get(self.stage, 0.0) + elapsed


# ---------------------------------------------------------------------- stages
def joint_spline(joint_path: JointPath) -> BSpline:
    """The joint spline ``q(s)`` the output is sampled from (:meth:`JointPath.spline`)."""
    return joint_path.spline()


def speed_limits(
    joint_path: JointPath,
    spline: BSpline,
    limits: Limits,
    sample_time: float,
    margin: float = 1.0,
    jerk_level: np.ndarray | None = None,
    stages: NumpyStages | None = None,
) -> SpeedLimits:
    """Stage 2: Eqs. 2-4 and the caps from joint velocity limits and path curvature.

    Args:
        joint_path: IK solution on the path samples.
        spline: :func:`joint_spline` of it.
        limits: the limits.
        sample_time: ``T`` of Eq. 1 [s].
        margin: fraction of each joint limit to aim for.
        jerk_level: (n,) joint jerk [rad/s^3] that the path's geometry alone may not exceed
            at constant speed; ``limits.joint_jerk * margin`` if ``None`` (no cap without a
            jerk limit).
        stages: NumPy or the compiled kernels (the same numbers; :func:`.stages.current` if
            ``None``).
    """
    s, q = joint_path.s, joint_path.q
    a = limits.joint_acceleration * margin
    if jerk_level is None and limits.joint_jerk is not None:
        jerk_level = limits.joint_jerk * margin
    return (stages or current()).speed_limits(
        s, q, spline, a, limits, sample_time, margin, jerk_level
    )


def lookahead_profile(
    s: np.ndarray,
    v_cap: np.ndarray,
    speed_lim: SpeedLimits,
    joint_path: JointPath,
    acceleration_limit: np.ndarray,
    method: Method = Method.LOOKAHEAD,
    repeats: int = 200,
    v_start: float = 0.0,
    v_end: float = 0.0,
) -> np.ndarray:
    """Stage 3: the look-ahead passes; returns the speed (m,) [m/s].

    The profile starts at ``v_start`` and ends at ``v_end`` (0: at rest; the paper's rule
    supports rest ends only). ``acceleration_limit`` is (n,) or, per sample, (m, n)
    [rad/s^2].
    """
    if method is Method.LOOKAHEAD_PAPER:
        return lookahead.paper_passes(s, v_cap, joint_path.dq_ds, acceleration_limit, repeats)
    x = lookahead.forward_pass(
        s, v_cap**2, speed_lim.dq, speed_lim.ddq, acceleration_limit, v_start**2
    )
    x = lookahead.backward_pass(s, x, speed_lim.dq, speed_lim.ddq, acceleration_limit, v_end**2)
    return np.sqrt(x)


def space_filter(v: np.ndarray, half_width: int, stages: NumpyStages | None = None) -> np.ndarray:
    """Stage 4: centred moving average of ``v^2`` over the samples; returns the speed (m,).

    ``stages`` as for :func:`speed_limits`.
    """
    return (stages or current()).space_filter(v, half_width)


def time_profile(
    s: np.ndarray,
    v: np.ndarray,
    dt: float,
    window: int,
    v_start: float = 0.0,
    v_end: float = 0.0,
    stages: NumpyStages | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stage 5: time law at the output rate, after the causal moving average.

    A path that starts (ends) at rest keeps the robot at rest on its first (last) two
    samples. A path entered at ``v_start > 0`` is filtered as if the motion had run at that
    speed before it, and the filter's delay, ``(window - 1) / 2`` samples (``window`` odd), is
    cut off, so that the output starts exactly at ``s[0]`` at ``v_start`` when the profile is
    constant over the first ``window`` samples (:func:`plan_joint_path` makes it so); the
    same at the end with ``v_end``. ``stages`` as for :func:`speed_limits`.

    Returns:
        ``(t, s_t, v_t)``, each (M,): times [s], arc length [m], speed [m/s].
    """
    # the profile's own end speeds (the cap may sit a hair below the requested ones)
    v_start = float(v[0]) if v_start > 0 else 0.0
    v_end = float(v[-1]) if v_end > 0 else 0.0
    if v_end > 0:
        v = _whole_periods(s, v, dt, v_start, v_end)
    s_f, v_f, m = (stages or current()).time_law(s, v, dt, window, v_start, v_end)
    delay = (window - 1) // 2
    first = delay if v_start > 0 else 0
    last = m - 1 + delay if v_end > 0 else len(s_f) - 1
    s_f, v_f = s_f[first : last + 1], v_f[first : last + 1]
    # a held end is constant over the filter's window, so the cut lands exactly on it; where
    # a refinement lowered the speed there, the end speed cannot be held
    for value, got, end in ((v_start, s_f[0], s[0]), (v_end, s_f[-1], s[-1])):
        if value > 0 and abs(got - end) > 1e-9:
            raise PlanningError(
                f"the path cannot be {'entered' if end == s[0] else 'left'} at {value:g} m/s: "
                f"the joints need a slower speed there"
            )
    if v_start > 0:
        s_f[0], v_f[0] = s[0], v_start
    else:  # one more rest sample: the finite-difference velocity is zero there
        s_f, v_f = np.concatenate([[s[0]], s_f]), np.concatenate([[0.0], v_f])
        s_f[1], v_f[1] = s[0], 0.0
    if v_end > 0:
        s_f[-1], v_f[-1] = s[-1], v_end
    else:
        s_f, v_f = np.concatenate([s_f, [s[-1]]]), np.concatenate([v_f, [0.0]])
    return np.arange(len(s_f)) * dt, s_f, v_f


def _whole_periods(
    s: np.ndarray, v: np.ndarray, dt: float, v_start: float, v_end: float
) -> np.ndarray:
    """The profile slowed by a hair between its held ends so that it lasts whole periods.

    A path left at a speed must reach its end exactly on an output sample; the speeds
    between the stretches held at ``v_start`` and ``v_end`` are divided by a factor ``f``
    (1 <= f < 1 + dt / duration), found by the secant method, so that the time law lasts a
    whole number of periods. The held ends keep their exact speeds.
    """
    t_end = timing.sample_times(s, v)[-1]
    target = np.ceil(t_end / dt - 1e-9) * dt
    if target - t_end <= 1e-12:
        return v
    free = np.ones(len(v), dtype=bool)
    for value, idx in ((v_start, np.arange(len(v))), (v_end, np.arange(len(v))[::-1])):
        if value > 0:
            held = np.abs(v[idx] - value) <= 1e-12
            run = int(np.argmin(held)) if not held.all() else len(v)
            free[idx[:run]] = False
    if not free.any():
        return v

    def duration(f: float) -> float:
        w = v.copy()
        w[free] /= f
        return float(timing.sample_times(s, w)[-1])

    f0, f1 = 1.0, 1.0 + (target - t_end) / t_end
    d0, d1 = t_end, duration(f1)
    for _ in range(8):
        if abs(d1 - target) < 1e-13 or d1 == d0:
            break
        f0, f1, d0 = f1, f1 + (target - d1) * (f1 - f0) / (d1 - d0), d1
        d1 = duration(f1)
    out = v.copy()
    out[free] /= f1
    return out


def build_trajectory(
    robot: Robot,
    path: CartesianPath,
    spline: BSpline,
    t: np.ndarray,
    s: np.ndarray,
    v: np.ndarray,
    dt: float,
    q: np.ndarray | None = None,
    derivatives: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    stages: NumpyStages | None = None,
) -> Trajectory:
    """Stage 6: joint positions at the output times from the joint spline ``q(s)``.

    ``q`` (M, n) are those positions when the caller already evaluated the spline at ``s``,
    and ``derivatives`` their :func:`~sprayplan.planning.trajectory.finite_differences` when it
    computed those too. ``stages`` as for :func:`speed_limits`.
    """
    stages = stages or current()
    s = np.clip(s, 0.0, path.length)
    q = spline(s) if q is None else q
    position = path.position(s, stages)
    if derivatives is None:
        return Trajectory.from_samples(t, s, v, position, q, robot.joint_names, dt, stages)
    qd, qdd, qddd = derivatives
    return Trajectory(t, s, v, position, q, qd, qdd, qddd, robot.joint_names, float(dt))


def _check_moving(s: np.ndarray, v: np.ndarray, speed: float, joint_path: JointPath) -> None:
    """Raise where the profile stops inside the path (a singular or unreachable stretch)."""
    slow = np.flatnonzero(v[1:-1] < 1e-6 * speed)
    if len(slow):
        k = int(slow[0]) + 1
        wp = joint_path.samples.nearest_waypoint(float(s[k]))
        raise PlanningError(
            f"the speed falls to zero at sample {k} (s = {s[k]:.4f} m, near waypoint {wp}): "
            f"a joint would need an unbounded velocity or acceleration there (singular "
            f"configuration? smallest Jacobian singular value "
            f"{joint_path.min_sigma[k]:.2g})"
        )


# ---------------------------------------------------------------------- refinement
# ---------------------------------------------------------------------- plan
def plan_joint_path(
    robot: Robot,
    path: CartesianPath,
    joint_path: JointPath,
    limits: Limits,
    settings: PlannerSettings | None = None,
    timings: dict[str, float] | None = None,
    *,
    entry_speed: float = 0.0,
    exit_speed: float = 0.0,
    speed_cap: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Plan:
    """Stages 2-6 and the verification on an already solved joint path.

    ``entry_speed`` and ``exit_speed`` [m/s] are the TCP speeds at the path's start and end
    (0: at rest), for paths that join others without a stop; ``speed_cap`` a TCP speed cap
    along the path; see :func:`plan`. The stages run
    compiled where ``settings.ik.backend`` says so (:func:`.stages.use`, chosen once here for
    the whole plan; same bits).
    """
    settings = settings or PlannerSettings()
    timings = {} if timings is None else timings
    with use_stages(settings.ik.backend, len(joint_path.s)) as stages:
        return _plan_joint_path(
            robot,
            path,
            joint_path,
            limits,
            settings,
            timings,
            (entry_speed, exit_speed),
            stages,
            speed_cap,
        )


@dataclass(frozen=True)
class _Setup:
    """What the refinement rounds of :func:`_plan_joint_path` share (stage 2's output)."""

    s: np.ndarray  # (N,) the path samples' arc lengths [m]
    spline: Any  # q(s), the joint spline
    lim: SpeedLimits  # the speed limits of stage 2 (:func:`speed_limits`)
    sig: np.ndarray  # the significant points of the look-ahead
    a_plan: np.ndarray  # (n,) the acceleration planned for [rad/s^2]
    ends: tuple[float, float]  # entry and exit speeds [m/s]
    ds: float  # the median sample step [m]
    dt: float  # the output period [s]
    reach_ahead: float  # how far ahead a tightening reaches [m]
    bounds: tuple[np.ndarray, ...] | None  # the exact passes' bounds (the paper's rule: None)


@dataclass
class _Rounds:
    """The state the refinement rounds change: the caps, the filter and the jerk's tightening."""

    v_cap: np.ndarray
    accel_scale: np.ndarray
    window: int
    refinements: int = 0
    widenings: int = 0
    jerk_excess: float = np.inf  # worst jerk ratio - 1 of the previous round
    jerk_boost: float = 1.0  # exponent multiplier of the jerk tightening, raised when it stalls


@dataclass(frozen=True)
class _Round:
    """One round's profiles and output, and the factors by which it must slow down."""

    v_pass: np.ndarray
    v_space: np.ndarray
    t_out: np.ndarray
    s_out: np.ndarray
    v_out: np.ndarray
    q_out: np.ndarray
    factor: np.ndarray
    jerk_ratio: float
    derivatives: Any
    tcp_out: np.ndarray | None


def _check_ends(ends: tuple[float, float], limits: Limits, settings: PlannerSettings, s) -> None:
    for name, value in zip(("entry_speed", "exit_speed"), ends, strict=True):
        if not (np.isfinite(value) and 0.0 <= value <= limits.speed):
            raise ScenarioError(name, value, f"must be in [0, {limits.speed:g}] m/s (the speed)")
    if any(ends) and settings.method is Method.LOOKAHEAD_PAPER:
        raise ScenarioError(
            "method", settings.method.value, "the paper's rule plans rest-to-rest paths only"
        )
    if len(s) < 3:
        raise PlanningError("the path needs at least 3 samples; use a shorter sample_time")


def _setup(
    joint_path: JointPath,
    limits: Limits,
    settings: PlannerSettings,
    timings: dict[str, float],
    ends: tuple[float, float],
    speed_cap: Callable[[np.ndarray], np.ndarray] | None,
    stages: NumpyStages,
) -> tuple[_Setup, _Rounds]:
    """Stage 2 (the speed limits), the caps and the filter window the rounds start from."""
    s = joint_path.s
    with _timed(timings, "limits"):
        spline = joint_spline(joint_path)
        # T of Eqs. 2-4 from the actual step (shorter than speed * sample_time on tiny paths)
        sample_time = min(settings.sample_time, float(s[1] - s[0]) / limits.speed)
        a_plan = limits.joint_acceleration * settings.margin
        # without a jerk limit, the path's own jerk is held to what the time filter gives a
        # full acceleration reversal, 2 qdd_lim / time_window: the jerk stays bounded
        jerk_level = (
            limits.joint_jerk * settings.margin
            if limits.joint_jerk is not None
            else 2.0 * a_plan / settings.time_window
        )
        lim = speed_limits(
            joint_path, spline, limits, sample_time, settings.margin, jerk_level, stages
        )
        sig = lookahead.significant_points(lim.v_eq4, settings.significant_spacing)

    dt = settings.output_dt
    jerk = None if limits.joint_jerk is None else limits.joint_jerk * settings.margin
    window = filters.jerk_window(a_plan, jerk, dt, int(np.ceil(settings.time_window / dt)))
    ds = float(np.median(np.diff(s)))
    reach_ahead = (settings.space_half_width + 2) * ds + 2 * dt * limits.speed

    v_cap = lim.v_cap.copy()
    if speed_cap is not None:  # the caller's cap along the path (a film's speed profile)
        cap = np.asarray(speed_cap(s), dtype=float)
        if cap.shape != s.shape or not np.all(cap > 0.0):
            raise ScenarioError("speed_cap", "...", "must give a positive speed at every sample")
        v_cap = np.minimum(v_cap, cap)
    if any(ends):
        window += 1 - window % 2  # odd: the filter's delay is a whole number of samples
        v_cap = _hold_end_speeds(s, v_cap, ends, dt, window, settings.space_half_width, ds)
    bounds = None  # the exact passes' bounds at full acceleration, for every round
    if settings.method is Method.LOOKAHEAD:
        bounds = stages.pass_bounds(s, lim, a_plan)
    setup = _Setup(s, spline, lim, sig, a_plan, ends, ds, dt, reach_ahead, bounds)
    return setup, _Rounds(v_cap, np.ones(len(s)), window)


def _round(
    robot: Robot,
    path: CartesianPath,
    joint_path: JointPath,
    limits: Limits,
    settings: PlannerSettings,
    timings: dict[str, float],
    su: _Setup,
    st: _Rounds,
    stages: NumpyStages,
) -> _Round:
    """Stages 3-6 once: the passes, the space filter, the time law, the output, its check."""
    s, lim, ends = su.s, su.lim, su.ends
    with _timed(timings, "passes"):
        if su.bounds is not None:  # the exact passes
            v_pass = stages.plan_passes(
                s, st.v_cap, st.accel_scale, lim, su.bounds, su.a_plan, ends
            )
        else:  # the paper's rule
            # a lowered acceleration also lowers the constant-speed limits that depend on it
            v_eff = np.minimum(st.v_cap, np.sqrt(st.accel_scale) * lim.v_accel)
            v_pass = lookahead_profile(
                s,
                v_eff,
                lim,
                joint_path,
                su.a_plan * st.accel_scale[:, None],
                settings.method,
                settings.paper_repeats,
                *ends,
            )
    with _timed(timings, "space_filter"):
        v_space = stages.space_filter_capped(v_pass, settings.space_half_width, lim.v_cap)
        _check_moving(s, v_space, limits.speed, joint_path)
    with _timed(timings, "time"):
        t_out, s_out, v_out = time_profile(s, v_space, su.dt, st.window, *ends, stages)
    with _timed(timings, "output"):
        s_clip = np.clip(s_out, 0.0, path.length)
        q_out = stages.spline_values(su.spline, s_clip)
        factor, jerk_ratio, derivatives = _required_scale(
            q_out, v_out, su.dt, limits, st.jerk_boost, stages
        )
    tcp_out = None
    if factor.min() >= 1.0:
        # last, the TCP speed as forward kinematics of the output joints measures it
        with _timed(timings, "check"):
            tcp_out = tcp_positions(robot, q_out, settings.ik.backend)  # same bits
            factor = _tcp_speed_scale(tcp_out, su.dt, limits.speed, stages)
    return _Round(
        v_pass, v_space, t_out, s_out, v_out, q_out, factor, jerk_ratio, derivatives, tcp_out
    )


def _refine(
    su: _Setup,
    st: _Rounds,
    rd: _Round,
    limits: Limits,
    settings: PlannerSettings,
    stages: NumpyStages,
) -> None:
    """Slow ``st`` down where round ``rd`` broke a limit; raise when out of refinements."""
    st.refinements += 1
    if st.refinements > settings.max_refinements:
        worst = 1.0 / float(rd.factor.min())
        at = float(rd.t_out[int(np.argmin(rd.factor))])
        raise PlanningError(
            f"could not meet every limit after {settings.max_refinements} refinements "
            f"(worst remaining ratio {worst:.4f} at t = {at:.3f} s)"
        )
    # the causal filter looks back over its window
    reach_back = (settings.space_half_width + 2) * su.ds + (st.window + 2) * su.dt * limits.speed
    st.v_cap, st.accel_scale = _tighten(
        st.v_cap, st.accel_scale, rd.v_space, su.s, rd.s_out, rd.factor, reach_back,
        su.reach_ahead, stages,
    )  # fmt: skip
    stalled = rd.jerk_ratio > 1.0 and (rd.jerk_ratio - 1.0) > 0.7 * st.jerk_excess
    st.jerk_excess = max(rd.jerk_ratio - 1.0, 0.0)
    if stalled and st.jerk_excess < 0.02 and st.jerk_boost < 16:
        # a small excess that the local slow-down barely moves: tighten harder there
        # (twice the exponent a round) rather than smooth the whole profile more
        st.jerk_boost *= 2.0
    elif stalled and st.refinements >= 5 and st.widenings < 4:
        # a jerk that local slow-downs only move along the path (its excess no longer
        # shrinks): smooth more (not sooner or more often: a wider filter also lifts the
        # dips of the profile; while the excess halves a round, as at 1 ms, it would only
        # cost time)
        st.window = int(np.ceil(st.window * 1.2))
        st.window += (1 - st.window % 2) if any(su.ends) else 0
        st.widenings += 1


def _check_end_speeds(ends: tuple[float, float], v_pass: np.ndarray) -> None:
    for name, value, got in zip(("entry", "exit"), ends, (v_pass[0], v_pass[-1]), strict=True):
        # (the speed cap sits a hair, 1e-6, below the desired speed: an end at full speed
        # runs at that cap)
        if value > 0 and abs(got - value) > 2e-6 * value:
            raise PlanningError(
                f"the path cannot be {'entered' if name == 'entry' else 'left'} at "
                f"{value:g} m/s: the joints allow at most {got:.4g} m/s there"
            )


def _plan_joint_path(
    robot: Robot,
    path: CartesianPath,
    joint_path: JointPath,
    limits: Limits,
    settings: PlannerSettings,
    timings: dict[str, float],
    ends_given: tuple[float, float],
    stages: NumpyStages,
    speed_cap: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Plan:
    """:func:`plan_joint_path` with its ``stages`` (chosen there): stage 2, then rounds of 3-6."""
    ends = (float(ends_given[0]), float(ends_given[1]))
    _check_ends(ends, limits, settings, joint_path.s)
    su, st = _setup(joint_path, limits, settings, timings, ends, speed_cap, stages)
    for name in ("passes", "space_filter", "time", "output", "check"):
        timings.setdefault(name, 0.0)
    while True:
        rd = _round(robot, path, joint_path, limits, settings, timings, su, st, stages)
        if rd.factor.min() >= 1.0:
            break
        _refine(su, st, rd, limits, settings, stages)
    _check_end_speeds(ends, rd.v_pass)
    with _timed(timings, "output"):
        traj = build_trajectory(
            robot, path, su.spline, rd.t_out, rd.s_out, rd.v_out, su.dt, rd.q_out, rd.derivatives,
            stages,
        )  # fmt: skip
    with _timed(timings, "check"):
        check = traj.check(limits, robot, tcp_positions=rd.tcp_out, stages=stages)
    profiles = SpeedStages(
        su.s, su.lim.v_eq4, st.v_cap, rd.v_pass, rd.v_space, rd.t_out, rd.v_out, su.sig
    )
    return Plan(
        traj, joint_path, limits, profiles, check, timings, st.refinements, settings.method.value
    )


def solve_joint_path(
    robot: Robot,
    path: CartesianPath,
    limits: Limits,
    settings: PlannerSettings,
    seed_q: np.ndarray | None = None,
    progress: Callable[[str, float], None] | None = None,
    timings: dict[str, float] | None = None,
) -> JointPath:
    """Stage 1: the samples of Eq. 1 and the IK along them, refined where needed.

    A path shorter than four steps gets four shorter ones (a rest-to-rest motion needs
    interior samples). Times go to ``timings["sampling"]`` and ``timings["ik"]``.
    """
    timings = {} if timings is None else timings
    with use_stages(settings.ik.backend) as stages:  # the path's arc length
        with _timed(timings, "sampling"):
            ds = min(limits.speed * settings.sample_time, path.length / 4)
            samples = path.sample(ds, stages)
        ik_progress = (
            None if progress is None else (lambda done, total: progress("ik", done / total))
        )
        with _timed(timings, "ik"):
            joint_path = solve_path(robot, path, samples, seed_q, settings.ik, ik_progress)
            joint_path = refine_joint_path(robot, path, joint_path, settings=settings.ik)
    return joint_path


def plan(
    robot: Robot,
    path: CartesianPath,
    limits: Limits,
    settings: PlannerSettings | None = None,
    seed_q: np.ndarray | None = None,
    progress: Callable[[str, float], None] | None = None,
    *,
    entry_speed: float = 0.0,
    exit_speed: float = 0.0,
    speed_cap: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Plan:
    """Plan the trajectory of ``robot`` along ``path`` within ``limits``.

    Args:
        robot: the robot (its TCP frame is the gun tip).
        path: the TCP path.
        limits: TCP speed and joint limits.
        settings: planner settings; the defaults if ``None``.
        seed_q: (n,) IK seed for the first sample [rad]; the robot's home if ``None``.
        progress: optional callback ``progress(stage, fraction_done)``.
        entry_speed: TCP speed at the path's start [m/s], 0 (at rest) to ``limits.speed``:
            the trajectory starts there at this speed with zero acceleration, to continue a
            motion that arrives at it; the speed is held over the first ``time_window`` or
            so (the filters need the stretch).
        exit_speed: the same at the path's end.
        speed_cap: a TCP speed cap along the path, ``speed_cap(s) -> (m,)`` [m/s] at arc
            lengths ``s`` (m,) [m], below ``limits.speed`` where the caller wants the gun
            slower (a film's speed profile); the look-ahead ramps into and out of it like
            any other cap. ``None``: ``limits.speed`` everywhere.

    Returns:
        The verified plan.

    Raises:
        IKError: a path sample cannot be reached on one configuration branch.
        PlanningError: the limits could not all be met.
    """
    settings = settings or PlannerSettings()
    if limits.n_joints != robot.n_joints:
        raise ScenarioError(
            "limits",
            limits.n_joints,
            f"has {limits.n_joints} joints, robot {robot.name} has {robot.n_joints}",
        )
    timings: dict[str, float] = {}
    joint_path = solve_joint_path(robot, path, limits, settings, seed_q, progress, timings)
    if progress is not None:
        progress("profile", 0.0)
    result = plan_joint_path(
        robot,
        path,
        joint_path,
        limits,
        settings,
        timings,
        entry_speed=entry_speed,
        exit_speed=exit_speed,
        speed_cap=speed_cap,
    )
    if progress is not None:
        progress("profile", 1.0)
    return result
