"""Space to time (Eqs. 9-10) and resampling, against closed-form motions."""

from __future__ import annotations

import numpy as np
import pytest

from sprayplan.planning.timing import resample, sample_times


def _uneven_grid(length: float, n: int, seed: int) -> np.ndarray:
    steps = np.random.default_rng(seed).uniform(0.5, 1.5, n)
    return np.concatenate([[0.0], np.cumsum(steps) / steps.sum() * length])


def test_sample_times_exact_for_constant_acceleration_ramp():
    a = 2.5
    s = _uneven_grid(0.8, 120, 0)
    v = np.sqrt(2 * a * s)  # from rest at constant acceleration
    t = sample_times(s, v)
    np.testing.assert_allclose(t, np.sqrt(2 * s / a), rtol=1e-12, atol=1e-15)


def test_sample_times_exact_for_a_stop_ramp_and_constant_speed():
    a, v0 = 1.5, 0.9
    L = v0**2 / (2 * a)  # distance to stop
    s = _uneven_grid(L, 80, 1)
    v = np.sqrt(np.maximum(v0**2 - 2 * a * s, 0.0))
    t = sample_times(s, v)
    # s(t) = v0 t - a t^2 / 2  =>  t = (v0 - sqrt(v0^2 - 2 a s)) / a
    np.testing.assert_allclose(t, (v0 - v) / a, rtol=1e-9, atol=1e-12)
    s = np.linspace(0, 2.0, 21)
    np.testing.assert_allclose(sample_times(s, np.full(21, 0.5)), s / 0.5, rtol=1e-12)


def test_sample_times_trapezoid_total():
    a, vc, L = 2.0, 1.0, 2.0
    s = np.linspace(0, L, 2001)
    v = np.minimum.reduce([np.full_like(s, vc), np.sqrt(2 * a * s), np.sqrt(2 * a * (L - s))])
    t = sample_times(s, v)
    expected = L / vc + vc / a  # trapezoid: ramp up and down at a, cruise at vc
    assert t[-1] == pytest.approx(expected, rel=1e-9)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)


def test_sample_times_finite_through_an_interior_stop():
    s = np.linspace(0, 1.0, 11)
    v = np.ones(11)
    v[5] = 0.0  # a stop inside: the average speed of the neighbouring steps is still > 0
    t = sample_times(s, v)
    assert np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(np.diff(t)[4:6], 0.1 / 0.5)


def test_resample_linear_ramp_gives_quadratic_arc_length():
    a = 2.0
    s = _uneven_grid(0.5, 50, 2)
    v = np.sqrt(2 * a * s)
    t = sample_times(s, v)
    dt = 0.004
    t_out, s_out, v_out = resample(t, s, v, dt)
    np.testing.assert_allclose(t_out, np.arange(len(t_out)) * dt, atol=1e-15)
    assert t_out[-1] >= t[-1] - 1e-12 and t_out[-2] < t[-1]  # first multiple at/after the end
    inside = t_out <= t[-1]
    np.testing.assert_allclose(s_out[inside], 0.5 * a * t_out[inside] ** 2, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(v_out[inside], a * t_out[inside], rtol=1e-9, atol=1e-15)
    assert s_out[-1] == s[-1] and v_out[-1] == v[-1]


def test_resample_piecewise_linear_speed_in_time():
    """Speed given as a piecewise-linear function of time: s is its exact integral."""
    t_k = np.array([0.0, 0.3, 0.7, 1.0, 1.25])
    v_k = np.array([0.0, 0.6, 0.6, 0.2, 0.0])
    s_k = np.concatenate([[0.0], np.cumsum(np.diff(t_k) * 0.5 * (v_k[1:] + v_k[:-1]))])
    np.testing.assert_allclose(sample_times(s_k, v_k), t_k, atol=1e-12)
    dt = 0.01
    t_out, s_out, v_out = resample(t_k, s_k, v_k, dt)
    for tt, ss, vv in zip(t_out, s_out, v_out, strict=True):
        tt = min(tt, t_k[-1])
        fine = np.linspace(0.0, tt, 4001)
        v_fine = np.interp(fine, t_k, v_k)
        integral = np.sum(0.5 * (v_fine[1:] + v_fine[:-1]) * np.diff(fine))
        assert vv == pytest.approx(np.interp(tt, t_k, v_k), abs=1e-12)
        assert ss == pytest.approx(integral, abs=1e-6)
    assert np.all(np.diff(s_out) >= 0)


def test_resample_end_on_a_grid_point():
    s = np.array([0.0, 1.0])
    v = np.array([1.0, 1.0])
    t = sample_times(s, v)  # exactly 1 s
    t_out, s_out, v_out = resample(t, s, v, 0.25)
    np.testing.assert_allclose(t_out, [0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(s_out, [0, 0.25, 0.5, 0.75, 1.0], atol=1e-12)
