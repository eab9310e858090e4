"""Moving averages of the space and time domains, against naive loops."""

from __future__ import annotations

import numpy as np
import pytest

from sprayplan.planning.filters import causal_moving_average, centred_moving_average, jerk_window


def _naive_centred(y: np.ndarray, h: int) -> np.ndarray:
    m = len(y)
    out = np.empty_like(y, dtype=float)
    for k in range(m):
        w = min(h, k, m - 1 - k)
        out[k] = np.mean(y[k - w : k + w + 1], axis=0)
    return out


def _naive_causal(y: np.ndarray, w: int, before: float, after: float) -> np.ndarray:
    m = len(y)
    out = []
    for j in range(m + w - 1):
        window = []
        for i in range(j - w + 1, j + 1):
            window.append(before if i < 0 else (after if i >= m else y[i]))
        out.append(sum(window) / w)
    return np.array(out)


@pytest.mark.parametrize("h", [0, 1, 3, 10, 60])
def test_centred_matches_naive_loop(h):
    y = np.random.default_rng(h).normal(size=101)
    np.testing.assert_allclose(centred_moving_average(y, h), _naive_centred(y, h), atol=1e-12)


def test_centred_on_2d_columns():
    y = np.random.default_rng(1).normal(size=(40, 3))
    got = centred_moving_average(y, 4)
    assert got.shape == y.shape
    for j in range(3):
        np.testing.assert_allclose(got[:, j], _naive_centred(y[:, j], 4), atol=1e-12)


def test_centred_keeps_ends_and_linear_signals():
    y = np.random.default_rng(2).normal(size=50)
    y[0], y[-1] = 0.0, 0.0  # rest states
    out = centred_moving_average(y, 7)
    assert out[0] == y[0] and out[-1] == y[-1]
    ramp = np.linspace(0.0, 3.0, 50)  # a symmetric window leaves a linear signal unchanged
    np.testing.assert_allclose(centred_moving_average(ramp, 7), ramp, atol=1e-12)


def test_centred_returns_a_new_array():
    y = np.arange(10.0)
    out = centred_moving_average(y, 0)
    out[0] = 99.0
    assert y[0] == 0.0
    centred_moving_average(y, 3)
    np.testing.assert_array_equal(y, np.arange(10.0))


@pytest.mark.parametrize("w", [1, 2, 5, 17])
def test_causal_matches_naive_loop(w):
    y = np.random.default_rng(w).normal(size=60)
    got = causal_moving_average(y, w, before=0.3, after=-1.2)
    assert got.shape == (len(y) + w - 1,)
    np.testing.assert_allclose(got, _naive_causal(y, w, 0.3, -1.2), atol=1e-12)


def test_causal_is_causal():
    y = np.zeros(40)
    y[20] = 1.0
    out = causal_moving_average(y, 5, 0.0, 0.0)
    assert np.all(out[:20] == 0.0)  # nothing before the impulse
    np.testing.assert_allclose(out[20:25], 0.2)
    assert np.all(out[25:] == 0.0)


def test_causal_preserves_sum_and_end_value():
    rng = np.random.default_rng(3)
    v = np.abs(rng.normal(size=80))
    w = 9
    out = causal_moving_average(v, w, 0.0, 0.0)
    assert out.sum() == pytest.approx(v.sum(), rel=1e-12)  # same distance travelled
    # applied to a position: ends at `after`
    s = np.cumsum(v)
    pos = causal_moving_average(s, w, 0.0, s[-1])
    # (to rounding: the cumulative-sum difference is not bit-exact, ~1e-15 relative)
    assert pos[-1] == pytest.approx(s[-1], rel=1e-13)
    assert pos[0] == pytest.approx(s[0] / w, rel=1e-12)
    assert np.all(np.diff(pos) >= -1e-12)  # a monotone position stays monotone
    # and differencing commutes with the filter
    np.testing.assert_allclose(
        np.diff(pos), causal_moving_average(np.diff(np.r_[0.0, s]), w, 0.0, 0.0)[1:], atol=1e-9
    )


@pytest.mark.parametrize("dt", [0.001, 0.004, 0.01])
def test_jerk_window_honours_the_jerk_limit(dt):
    a = np.array([9.4, 9.4, 9.4, 20.0, 25.0, 30.0])
    j = np.array([200.0, 150.0, 300.0, 2000.0, 900.0, 5000.0])
    W = jerk_window(a, j, dt, minimum=3)
    assert W >= 3
    assert np.all(2 * a / (W * dt) <= j * (1 + 1e-12))
    if W > 3:  # the smallest such width
        assert np.any(2 * a / ((W - 1) * dt) > j)


def test_jerk_window_minimum_and_no_limit():
    a = np.array([1.0, 2.0])
    assert jerk_window(a, None, 0.004, minimum=7) == 7
    assert jerk_window(a, None, 0.004, minimum=0) == 1
    assert jerk_window(a, np.array([1e9, 1e9]), 0.004, minimum=12) == 12
