"""The verify-and-tighten step of the planner: where the output breaks a limit, slow down there.

:func:`_required_scale` says by how much each output sample must slow for every joint limit
(velocity, acceleration, jerk) to hold, :func:`_tcp_speed_scale` the same for the TCP speed
by forward kinematics; :func:`_tighten` lowers the speed caps (and the acceleration scale)
of the path samples around the offending ones, within the filters' reach, for the next round
of :func:`sprayplan.planning.planner.plan`. :func:`_hold_end_speeds` holds a moving end's
speed over that reach. The first three run by the stages they are given (:mod:`.stages`:
NumPy or the compiled kernels, with the same numbers).

May import: :mod:`.limits`, :mod:`.stages`.
"""

from __future__ import annotations

import numpy as np

from .limits import Limits
from .stages import NumpyStages, current


def _required_scale(
    q: np.ndarray,
    v: np.ndarray,
    dt: float,
    limits: Limits,
    jerk_boost: float = 1.0,
    stages: NumpyStages | None = None,
) -> tuple[np.ndarray, float, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """Per output sample, the factor on ``x = v^2`` that would bring every ratio to <= 1.

    Args:
        q: (M, n) output joint positions [rad].
        v: (M,) output speed [m/s].
        dt: output period [s].
        limits: the limits to meet.
        jerk_boost: multiplier of the jerk term's exponent (raised where the jerk tightening
            stalls).
        stages: NumPy or the compiled kernels (:func:`~.stages.current` if ``None``).

    Returns:
        ``(factor, jerk_ratio, derivatives)``: (M,) factors (1 where every limit holds), the
        worst ratio to the jerk limit (0 without one; where it is at most 1, compiled, a
        lower bound), and ``finite_differences(q, dt)`` (``None`` compiled).
    """
    return (stages or current()).required_scale(q, v, dt, limits, jerk_boost)


def _tcp_speed_scale(
    fk: np.ndarray, dt: float, speed: float, stages: NumpyStages | None = None
) -> np.ndarray:
    """Per output sample, the factor on ``x`` that keeps the TCP speed <= speed.

    Args:
        fk: (M, 3) TCP positions by forward kinematics of the output joints [m].
        dt: output period [s].
        speed: the desired TCP speed [m/s].
        stages: as for :func:`_required_scale`.
    """
    return (stages or current()).tcp_speed_scale(fk, dt, speed)


def _tighten(
    v_cap: np.ndarray,
    accel_scale: np.ndarray,
    v_space: np.ndarray,
    s_samples: np.ndarray,
    s_out: np.ndarray,
    factor: np.ndarray,
    reach_back: float,
    reach_ahead: float,
    stages: NumpyStages | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Tighten the profile around the arc lengths whose output samples need ``factor < 1``.

    Both the speed cap (for violations at a constant speed) and the acceleration the passes
    may use (for violations on a ramp, which a lower cap alone only moves) are scaled by
    ``factor`` on the samples that influence the offending output sample: those up to
    ``reach_back`` behind it (the causal filter looks back) and ``reach_ahead`` in front.
    ``stages``: as for :func:`_required_scale`.
    """
    return (stages or current()).tighten(
        v_cap, accel_scale, v_space, s_samples, s_out, factor, reach_back, reach_ahead
    )


def _hold_end_speeds(
    s: np.ndarray,
    v_cap: np.ndarray,
    ends: tuple[float, float],
    dt: float,
    window: int,
    half_width: int,
    ds: float,
) -> np.ndarray:
    """Cap the speed at the entry (exit) speed near a moving end, so that it is constant there.

    Over the first (last) ``window + 2`` output periods plus the space filter's reach, the
    profile then runs at exactly the end speed, and the filters leave it so: the output
    starts (ends) at that speed, with zero acceleration. Where the cap is already lower the
    path cannot be entered (left) at that speed; :func:`plan_joint_path` reports it.
    """
    cap = v_cap.copy()
    for value, at_start in ((ends[0], True), (ends[1], False)):
        if value <= 0:
            continue
        reach = value * dt * (window + 2) + 2 * (half_width + 1) * ds
        near = s <= s[0] + reach if at_start else s >= s[-1] - reach
        cap[near] = np.minimum(cap[near], value)
    return cap
