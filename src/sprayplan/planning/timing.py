"""From the space domain to the time domain: Eqs. 9-10 and resampling (step 9).

The speed profile lives on the path samples ``s_k``; :func:`sample_times` gives the time at
which each sample is reached and :func:`resample` the arc length and speed at the
controller's rate ``dt``.
"""

from __future__ import annotations

import numpy as np

from ..errors import PlanningError

__all__ = ["sample_times", "output_samples", "resample"]

_MIN_SPEED = 1e-9  # m/s: floor for interior samples, so no step takes forever
_MAX_OUTPUT_SAMPLES = 2e7


def sample_times(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Time at each sample (Eq. 9 with the step's average speed).

    ``t_{k+1} = t_k + (s_{k+1} - s_k) / ((v_k + v_{k+1}) / 2)``: exact for a speed that varies
    linearly in time over the step (Eq. 10), and finite at the rest points.

    Args:
        s: (m,) arc length [m].
        v: (m,) speed [m/s], zero allowed at the ends only.

    Returns:
        (m,) times [s], ``t[0] = 0``.
    """
    v = np.asarray(v, dtype=float)
    vbar = np.maximum(0.5 * (v[1:] + v[:-1]), _MIN_SPEED)
    return np.concatenate([[0.0], np.cumsum(np.diff(s) / vbar)])


def output_samples(duration: float, dt: float) -> int:
    """Number of output samples of a time law lasting ``duration`` [s] at period ``dt`` [s].

    The samples are ``0, dt, ...`` up to the first multiple of ``dt`` at or after the end.

    Raises:
        PlanningError: the duration is not finite, or would need over 2e7 samples.
    """
    if not np.isfinite(duration) or duration / dt > _MAX_OUTPUT_SAMPLES:
        raise PlanningError(
            f"the trajectory would last {duration:.3g} s, over {_MAX_OUTPUT_SAMPLES:.0e} output "
            f"samples at output_dt = {dt} s"
        )
    return int(np.ceil(duration / dt - 1e-9)) + 1


def resample(
    t: np.ndarray, s: np.ndarray, v: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length and speed at times ``0, dt, 2 dt, ...`` (Eq. 10).

    Within a step the speed is linear in time, so the arc length is quadratic; the grid runs
    to the first multiple of ``dt`` at or after the end, where the arc length stays at the end.

    Returns:
        ``(t_out, s_out, v_out)``, each (M,).
    """
    n_out = output_samples(float(t[-1]), dt)
    t_out = np.arange(n_out) * dt
    k = np.clip(np.searchsorted(t, t_out, side="right") - 1, 0, len(t) - 2)
    tau = np.clip(t_out - t[k], 0.0, None)
    step = t[k + 1] - t[k]
    slope = (v[k + 1] - v[k]) / step
    v_out = np.where(t_out >= t[-1], v[-1], v[k] + slope * np.minimum(tau, step))
    s_out = s[k] + v[k] * np.minimum(tau, step) + 0.5 * slope * np.minimum(tau, step) ** 2
    s_out = np.where(t_out >= t[-1], s[-1], np.minimum(s_out, s[-1]))
    return t_out, s_out, v_out
