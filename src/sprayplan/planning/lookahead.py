"""The paper's look-ahead in the space domain: steps 3-7 of ``ALGORITHM.md``.

Every function here works on the path samples (arc length ``s``, shape ``(m,)``) and the
joint path ``q`` (shape ``(m, n)``) and returns a new array; nothing is modified in place.

Speeds: ``v`` is the TCP speed along the path [m/s]; ``x = v^2`` [m^2/s^2] is the phase-plane
variable in which the joint acceleration along the path is affine,
``qdd = q'(s) * (dx/ds) / 2 + q''(s) * x``.

The exact passes walk the ramps in Python loops here. A plan with the compiled kernels in use
does not call them: it runs both passes in one compiled call,
:func:`sprayplan.kernels.plan_kernel.plan_passes`.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "constant_speed_accelerations",
    "minimum_times",
    "tangential_speed_limit",
    "joint_velocity_speed_limit",
    "curvature_speed_limit",
    "jerk_speed_limit",
    "significant_points",
    "forward_pass",
    "backward_pass",
    "paper_passes",
]

#: |q'| (or the backward pass's coefficient) at or below which a joint bounds nothing
TINY = 1e-12


def constant_speed_accelerations(s: np.ndarray, q: np.ndarray, speed: float) -> np.ndarray:
    """Joint accelerations when the path is run at constant ``speed`` (Eq. 2).

    ``qdd_k = (q_{k+1} - 2 q_k + q_{k-1}) / T^2`` with ``T = ds / speed``; the uneven last
    step uses the three-point second difference on an uneven grid. The end samples take
    their neighbour's value.

    Args:
        s: (m,) arc length [m], m >= 3 for a non-trivial result.
        q: (m, n) joint positions [rad].
        speed: the desired TCP speed ``v_c`` [m/s].

    Returns:
        (m, n) joint accelerations [rad/s^2].
    """
    q = np.asarray(q, dtype=float)
    out = np.zeros_like(q)
    if len(s) < 3:
        return out
    h0 = np.diff(s)[:-1, None]
    h1 = np.diff(s)[1:, None]
    d2 = 2.0 * ((q[2:] - q[1:-1]) / h1 - (q[1:-1] - q[:-2]) / h0) / (h0 + h1)
    out[1:-1] = d2 * speed**2
    out[0], out[-1] = out[1], out[-2]
    return out


def minimum_times(
    qdd_constant: np.ndarray, acceleration_limit: np.ndarray, sample_time: float
) -> np.ndarray:
    """Shortest interval per joint and sample that keeps Eq. 2 within the limit (Eq. 3).

    ``T'_{i,k} = sqrt(|q_{i,k+1} - 2 q_{i,k} + q_{i,k-1}| / qdd_lim_i)``, written with the
    constant-speed accelerations: ``T' = T sqrt(|qdd_k| / qdd_lim)``.

    Returns:
        (m, n) minimum times [s].
    """
    return sample_time * np.sqrt(np.abs(qdd_constant) / np.asarray(acceleration_limit))


def tangential_speed_limit(min_times: np.ndarray, sample_time: float, speed: float) -> np.ndarray:
    """TCP speed limit of Eq. 4: ``v_t = v_c T / max(T, max_i T'_i)``, shape (m,) [m/s]."""
    worst = np.max(min_times, axis=1) if min_times.size else np.zeros(len(min_times))
    return speed * sample_time / np.maximum(sample_time, worst)


def joint_velocity_speed_limit(dq_ds: np.ndarray, velocity_limit: np.ndarray) -> np.ndarray:
    """TCP speed at which the fastest joint reaches its velocity limit: ``min_i qd_lim / |q'_i|``.

    Args:
        dq_ds: (m, n) joint velocity per unit TCP speed [rad/m].
        velocity_limit: (n,) [rad/s].

    Returns:
        (m,) speed limits [m/s] (``inf`` where no joint moves).
    """
    with np.errstate(divide="ignore", over="ignore"):
        ratio = np.asarray(velocity_limit) / np.abs(dq_ds)
    return np.min(ratio, axis=1)


def curvature_speed_limit(ddq_dss: np.ndarray, acceleration_limit: np.ndarray) -> np.ndarray:
    """Largest constant speed at which ``|q''(s)| v^2`` stays within the limit, (m,) [m/s].

    The continuous form of Eq. 2-4, with ``q''`` from the joint spline; the look-ahead passes
    need it so that every capped sample is feasible at zero path acceleration.
    """
    with np.errstate(divide="ignore", over="ignore"):
        x = np.asarray(acceleration_limit) / np.abs(ddq_dss)
    return np.sqrt(np.min(x, axis=1))


def jerk_speed_limit(d3q_ds3: np.ndarray, jerk_limit: np.ndarray) -> np.ndarray:
    """Largest constant speed at which ``|d3q/ds3| v^3`` stays within the jerk limit, (m,).

    At constant speed the joint jerk is the third derivative of the joints' path times
    ``v^3``; where that path turns sharply, this term alone can exceed a jerk limit, whatever
    the filters do.

    Args:
        d3q_ds3: (m, n) third derivative of the joint spline [rad/m^3].
        jerk_limit: (n,) [rad/s^3].

    Returns:
        (m,) speed limits [m/s] (``inf`` where the third derivative is zero).
    """
    with np.errstate(divide="ignore", over="ignore"):
        x = np.asarray(jerk_limit) / np.abs(d3q_ds3)
    return np.cbrt(np.min(x, axis=1))


def significant_points(v: np.ndarray, spacing: int) -> np.ndarray:
    """Indices of the significant points of a speed profile (step 6).

    The local minima of ``v`` (where the path turns or nears a singularity; plateaus count
    once, at their first sample), the two end samples, and every ``spacing``-th sample.

    Returns:
        Sorted unique indices, dtype int.
    """
    v = np.asarray(v, dtype=float)
    m = len(v)
    if m <= 2:
        return np.arange(m)
    left = np.concatenate([[np.inf], v[:-1]])
    right = np.concatenate([v[1:], [np.inf]])
    minima = np.flatnonzero((v < left) & (v <= right))
    regular = np.arange(0, m, max(1, int(spacing)))
    return np.unique(np.concatenate([[0, m - 1], minima, regular]))


def _affine_bounds_forward(
    dq: np.ndarray, ddq: np.ndarray, a: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the path acceleration bound ``u_hi(x) = min_i (A_i - B_i x)``: (A, B)."""
    mag = np.abs(dq)
    active = mag > TINY
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        A = np.where(active, a / mag, np.inf)
        B = np.where(active, ddq / np.where(active, dq, 1.0), 0.0)
    return A, B


def forward_pass(
    s: np.ndarray,
    x_cap: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    acceleration_limit: np.ndarray,
    x_start: float = 0.0,
) -> np.ndarray:
    """The rightward pass, solved exactly in the phase plane (step 7, acceleration ramps).

    From ``x_k`` the next sample takes the largest ``x_{k+1} <= x_cap[k+1]`` for which every
    joint acceleration at sample ``k``, ``q'_k (x_{k+1} - x_k) / (2 ds) + q''_k x_k``, stays
    within its limit. Starting from each local minimum and walking right, as the paper does,
    gives the same profile as this single sweep (the ramps from the minima are its pieces).

    Args:
        s: (m,) arc length [m].
        x_cap: (m,) upper bound on ``v^2`` [m^2/s^2] (the constant-speed limits).
        dq: (m, n) ``q'(s)`` [rad/m].
        ddq: (m, n) ``q''(s)`` [rad/m^2].
        acceleration_limit: (n,) or per sample (m, n) [rad/s^2].
        x_start: ``v^2`` at the first sample (0: the path starts at rest).

    Returns:
        (m,) ``v^2`` after the pass.
    """
    a = np.broadcast_to(np.asarray(acceleration_limit, dtype=float), np.shape(dq))
    cap = np.asarray(x_cap, dtype=float)
    A, B = _affine_bounds_forward(dq, ddq, a)
    ds2 = 2.0 * np.diff(s)
    m = len(cap)
    x = cap.copy()
    x[0] = min(float(x_start), cap[0])
    # where the cap itself cannot be followed (the ramps start there); elsewhere x = cap
    with np.errstate(invalid="ignore"):
        reach = cap[:-1] + ds2 * np.min(A[:-1] - B[:-1] * cap[:-1, None], axis=1)
    starts = np.flatnonzero(~(reach >= cap[1:]))
    k = 0 if x[0] < cap[0] else (int(starts[0]) if len(starts) else m - 1)
    while k < m - 1:
        xk = float(x[k])
        while k < m - 1:  # walk the ramp until it meets the cap
            Ak, Bk = A[k].tolist(), B[k].tolist()
            nxt = xk + ds2[k] * min([ai - bi * xk for ai, bi in zip(Ak, Bk, strict=True)])
            k += 1
            if nxt >= cap[k]:
                break
            xk = nxt if nxt > 0.0 else 0.0
            x[k] = xk
        i = np.searchsorted(starts, k)
        k = int(starts[i]) if i < len(starts) else m - 1
    return x


def backward_pass(
    s: np.ndarray,
    x: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    acceleration_limit: np.ndarray,
    x_end: float = 0.0,
) -> np.ndarray:
    """The leftward pass over the whole profile, solved exactly (step 7, deceleration ramps).

    Walking from the end, each sample takes the largest ``x_k`` not above its current value
    for which every joint acceleration at sample ``k`` (the same discrete constraint as
    :func:`forward_pass`) stays within its limit given ``x_{k+1}``. After both passes every
    step satisfies the constraint.

    Returns:
        (m,) ``v^2`` after the pass.
    """
    s = np.asarray(s, dtype=float)
    a = np.broadcast_to(np.asarray(acceleration_limit, dtype=float), np.shape(dq))[:-1]
    h2 = 2.0 * np.diff(s)[:, None]
    c = ddq[:-1] - dq[:-1] / h2  # coefficient of x_k
    mag = np.abs(c)
    active = mag > TINY
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        A = np.where(active, a / mag, np.inf)
        B = np.where(active, -np.sign(c) * dq[:-1] / (h2 * np.where(active, mag, 1.0)), 0.0)
    x = np.asarray(x, dtype=float)
    out = x.copy()
    m = len(x)
    out[-1] = min(float(x_end), x[-1])
    # where x_k is too high for the x_{k+1} that follows (a ramp ends there); elsewhere kept
    with np.errstate(invalid="ignore"):
        hi_all = np.min(A + B * x[1:, None], axis=1)
    ends = np.flatnonzero(~(hi_all >= x[:-1]))
    k = m - 2 if out[-1] < x[-1] else (int(ends[-1]) if len(ends) else -1)
    while k >= 0:
        xk1 = float(out[k + 1])
        while k >= 0:  # walk the ramp leftwards until it meets the profile
            hi = min([ai + bi * xk1 for ai, bi in zip(A[k].tolist(), B[k].tolist(), strict=True)])
            if hi >= x[k]:
                break
            xk1 = hi if hi > 0.0 else 0.0
            out[k] = xk1
            k -= 1
        i = int(np.searchsorted(ends, k)) - 1  # the next ramp end to the left of k
        k = int(ends[i]) if i >= 0 else -1
    return out


def paper_passes(
    s: np.ndarray,
    v_limit: np.ndarray,
    dq_ds: np.ndarray,
    acceleration_limit: np.ndarray,
    repeats: int = 200,
) -> np.ndarray:
    """The paper's own rule (Eqs. 5-8), kept as the faithful reference.

    Rightward over the acceleration ramps, then leftward over the deceleration ramps; at a
    step ``k -> k+1``: average speed and travel time (Eq. 5), average joint acceleration from
    the joint velocities ``qd = J^-1 v`` (Eqs. 6, 8), and when ``gamma = max_i |qdd_i| /
    qdd_lim_i > 1`` the speed at ``k+1`` is pulled toward ``v_k`` by ``1 / gamma`` (Eq. 7).
    One application does not bring ``gamma`` to 1, so the rule is repeated at a step up to
    ``repeats`` times; it can stall where neighbouring speeds are nearly equal, which is why
    :func:`forward_pass` / :func:`backward_pass` are the default.

    Args:
        s: (m,) arc length [m].
        v_limit: (m,) constant-speed limit (Eq. 4 and the velocity cap) [m/s].
        dq_ds: (m, n) ``J^-1 x tangent`` per unit speed [rad/m] (Eq. 8).
        acceleration_limit: (n,) or per sample (m, n) [rad/s^2].
        repeats: applications of Eq. 7 allowed per step.

    Returns:
        (m,) speed profile [m/s], starting and ending at rest.
    """
    v = np.array(v_limit, dtype=float)
    v[0] = v[-1] = 0.0
    a = np.broadcast_to(np.asarray(acceleration_limit, dtype=float), np.shape(dq_ds))
    ds = np.diff(s)

    def relax(k_from: int, k_to: int, step: float) -> None:
        for _ in range(repeats):
            vbar = 0.5 * (v[k_from] + v[k_to])
            if vbar <= 0:
                return
            dt = step / vbar  # Eq. 5
            qdd = (dq_ds[k_to] * v[k_to] - dq_ds[k_from] * v[k_from]) / dt  # Eqs. 6, 8
            gamma = np.max(np.abs(qdd) / a[k_to])
            if gamma <= 1.0:
                return
            v[k_to] = v[k_from] + (v[k_to] - v[k_from]) / gamma  # Eq. 7

    for k in range(len(v) - 1):  # rightwards: acceleration ramps
        if v[k + 1] > v[k]:
            relax(k, k + 1, ds[k])
    for k in range(len(v) - 1, 0, -1):  # leftwards: deceleration ramps
        if v[k - 1] > v[k]:
            relax(k, k - 1, ds[k - 1])
    return v
