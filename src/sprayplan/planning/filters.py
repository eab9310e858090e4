"""Moving averages: the centred filter of the space domain and the causal one of the time domain.

Steps 8 and 10 of ``ALGORITHM.md``. Both are plain moving averages computed with cumulative
sums (O(m)); both return new arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["centred_moving_average", "causal_moving_average", "jerk_window"]


def centred_moving_average(y: np.ndarray, half_width: int) -> np.ndarray:
    """Centred moving average over ``2 * half_width + 1`` samples (step 8).

    Near the ends the window shrinks symmetrically (sample ``k`` averages ``k`` samples on
    each side at most), so the end values, the rest states, are kept exactly.

    Args:
        y: (m,) or (m, d) samples.
        half_width: samples on each side of the centre, >= 0.

    Returns:
        Array of the shape of ``y``.
    """
    y = np.asarray(y, dtype=float)
    m = len(y)
    h = int(half_width)
    if h <= 0 or m < 3:
        return y.copy()
    k = np.arange(m)
    w = np.minimum(np.minimum(k, m - 1 - k), h)
    c = np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(y, axis=0)])
    total = c[k + w + 1] - c[k - w]
    width = (2 * w + 1).reshape((-1,) + (1,) * (y.ndim - 1))
    return total / width


def causal_moving_average(
    y: np.ndarray,
    width: int,
    before: float,
    after: float,
    slope_before: float = 0.0,
    slope_after: float = 0.0,
) -> np.ndarray:
    """Causal moving average over the last ``width`` samples (step 10).

    The signal is extended ahead of its first sample with ``before - k slope_before`` (``k``
    samples before it) and beyond its last with ``after + k slope_after``, and the output runs
    ``width - 1`` samples past the input: output ``j`` is the mean of samples
    ``j - width + 1 .. j``. Applied to the position ``s(t)``, this is the same filter applied
    to the speed (a moving average commutes with differencing), and with zero slopes (a path
    at rest at its ends) the filtered position still ends exactly at ``after``. A slope is
    the motion before the start (after the end) of a path entered (left) at a speed, per
    sample.

    Args:
        y: (m,) samples.
        width: window length in samples, >= 1.
        before: value before the first sample.
        after: value after the last sample.
        slope_before: change per sample of the extension before the first sample.
        slope_after: change per sample of the extension after the last sample.

    Returns:
        (m + width - 1,) filtered samples.
    """
    y = np.asarray(y, dtype=float)
    w = max(1, int(width))
    k = np.arange(1, w)
    padded = np.concatenate([before - slope_before * k[::-1], y, after + slope_after * k])
    c = np.concatenate([[0.0], np.cumsum(padded)])
    return (c[w:] - c[:-w]) / w


def jerk_window(
    acceleration_limit: np.ndarray, jerk_limit: np.ndarray | None, dt: float, minimum: int
) -> int:
    """Width of the causal filter that honours a jerk limit, in samples.

    A moving average of width ``W`` turns an acceleration step of at most ``2 qdd_lim`` (full
    acceleration to full deceleration) into a ramp of duration ``W dt``, so the jerk stays
    below ``2 qdd_lim / (W dt)``; the width is the smallest one that keeps that below the jerk
    limit for every joint, and at least ``minimum``.
    """
    if jerk_limit is None:
        return max(1, int(minimum))
    need = np.max(2.0 * np.asarray(acceleration_limit) / (np.asarray(jerk_limit) * dt))
    return max(int(minimum), int(np.ceil(need)))
