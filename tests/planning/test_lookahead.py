"""The look-ahead (steps 3-7): Eqs. 2-4, the speed caps, significant points and the passes.

The passes are checked on synthetic joint paths ``q_i(s) = A_i sin(w_i s + p_i)`` against the
discrete constraint, evaluated by an independent loop, and against a linear program that
finds the largest feasible profile by other means.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.sparse import lil_matrix

from sprayplan.planning import lookahead

REL = 1e-9


def _joint_path(s: np.ndarray, seed: int, n: int = 3):
    rng = np.random.default_rng(seed)
    A = rng.uniform(0.2, 0.8, n)
    w = rng.uniform(2.0, 8.0, n)
    p = rng.uniform(0, 2 * np.pi, n)
    arg = np.outer(s, w) + p
    return A * np.sin(arg), A * w * np.cos(arg), -A * w**2 * np.sin(arg)


def _grid(kind: str) -> np.ndarray:
    if kind == "uniform":
        return np.linspace(0.0, 1.5, 151)
    rng = np.random.default_rng(7)
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.004, 0.016, 150))])


def _cap(ddq: np.ndarray, a: np.ndarray, v_c: float) -> np.ndarray:
    """v^2 cap: the desired speed and zero-path-acceleration feasibility, by hand."""
    x = np.full(len(ddq), v_c**2)
    for k in range(len(ddq)):
        for i in range(ddq.shape[1]):
            if ddq[k, i] != 0:
                x[k] = min(x[k], a[i] / abs(ddq[k, i]))
    return x


def _violations(s, x, dq, ddq, a) -> list[tuple[int, int, float]]:
    """Steps (k, joint, value) where |q'_k (x_{k+1} - x_k)/(2 ds) + q''_k x_k| > a (1 + REL)."""
    bad = []
    for k in range(len(s) - 1):
        ds = s[k + 1] - s[k]
        for i in range(dq.shape[1]):
            acc = dq[k, i] * (x[k + 1] - x[k]) / (2.0 * ds) + ddq[k, i] * x[k]
            lim = a[k, i] if np.ndim(a) == 2 else a[i]
            if abs(acc) > lim * (1.0 + REL):
                bad.append((k, i, acc))
    return bad


def _largest_feasible(s, dq, ddq, a, cap) -> np.ndarray:
    """The largest feasible v^2 profile (max sum) by linear programming, at rest at both ends."""
    m, n = dq.shape
    A = lil_matrix((2 * n * (m - 1), m))
    b = np.empty(2 * n * (m - 1))
    row = 0
    for k in range(m - 1):
        h2 = 2.0 * (s[k + 1] - s[k])
        for i in range(n):
            c1, c0 = dq[k, i] / h2, ddq[k, i] - dq[k, i] / h2
            for sign in (1.0, -1.0):
                A[row, k + 1], A[row, k] = sign * c1, sign * c0
                b[row] = a[i]
                row += 1
    bounds = [(0.0, float(c)) for c in cap]
    bounds[0] = bounds[-1] = (0.0, 0.0)
    res = linprog(-np.ones(m), A_ub=A.tocsr(), b_ub=b, bounds=bounds, method="highs")
    assert res.status == 0, res.message
    return res.x


def _passes(s, cap, dq, ddq, a):
    x = lookahead.forward_pass(s, cap, dq, ddq, a)
    return lookahead.backward_pass(s, x, dq, ddq, a)


# ---------------------------------------------------------------------- Eqs. 2-4
def test_constant_speed_accelerations_uniform():
    s = np.linspace(0.0, 1.0, 41)
    q, _, _ = _joint_path(s, 1)
    speed = 0.8
    T = (s[1] - s[0]) / speed
    got = lookahead.constant_speed_accelerations(s, q, speed)
    for k in range(1, len(s) - 1):
        np.testing.assert_allclose(got[k], (q[k + 1] - 2 * q[k] + q[k - 1]) / T**2, rtol=1e-9)
    np.testing.assert_array_equal(got[0], got[1])
    np.testing.assert_array_equal(got[-1], got[-2])


def test_constant_speed_accelerations_uneven_grid_is_exact_for_quadratics():
    s = np.concatenate([np.linspace(0.0, 1.0, 11), [1.037]])  # uneven last step
    c = np.array([0.3, -1.2])
    q = np.outer(s**2, c) + np.outer(s, [0.5, 0.1])
    speed = 1.3
    got = lookahead.constant_speed_accelerations(s, q, speed)
    np.testing.assert_allclose(got, np.tile(2 * c * speed**2, (len(s), 1)), rtol=1e-9)


def test_constant_speed_accelerations_short_input():
    q = np.array([[0.0, 1.0], [0.5, 2.0]])
    np.testing.assert_array_equal(
        lookahead.constant_speed_accelerations(np.array([0.0, 0.1]), q, 1.0), np.zeros((2, 2))
    )


def test_minimum_times_and_tangential_limit_eq3_eq4():
    s = np.linspace(0.0, 1.5, 151)
    q, _, _ = _joint_path(s, 2)
    speed, a = 1.0, np.array([2.0, 3.0, 4.0])
    T = (s[1] - s[0]) / speed
    qdd = lookahead.constant_speed_accelerations(s, q, speed)
    t_min = lookahead.minimum_times(qdd, a, T)
    v_t = lookahead.tangential_speed_limit(t_min, T, speed)
    for k in range(1, len(s) - 1):
        d2 = np.abs(q[k + 1] - 2 * q[k] + q[k - 1])
        np.testing.assert_allclose(t_min[k], np.sqrt(d2 / a), rtol=1e-9)  # Eq. 3
        assert v_t[k] == pytest.approx(speed * T / max(T, np.sqrt(d2 / a).max()), rel=1e-12)
        # at v_t the same second differences take T_k = ds / v_t: within the limit, and
        # at the limit for the worst joint wherever v_t is reduced
        acc = d2 / ((s[1] - s[0]) / v_t[k]) ** 2
        assert np.all(acc <= a * (1 + 1e-9))
        if v_t[k] < speed * (1 - 1e-12):
            assert np.max(acc / a) == pytest.approx(1.0, rel=1e-9)
    assert np.all(v_t <= speed) and np.any(v_t < 0.9 * speed)


def test_joint_velocity_speed_limit():
    dq = np.array([[1.0, -2.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.1, -4.0]])
    qd_lim = np.array([2.0, 3.0, 6.0])
    v = lookahead.joint_velocity_speed_limit(dq, qd_lim)
    assert v[1] == np.inf
    for k in (0, 2):
        ratio = np.abs(dq[k]) * v[k] / qd_lim
        assert ratio.max() == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(v[[0, 2]], [1.5, 1.5])


def test_curvature_speed_limit():
    s = np.linspace(0.0, 1.5, 151)
    _, _, ddq = _joint_path(s, 3)
    a = np.array([2.0, 3.0, 4.0])
    v = lookahead.curvature_speed_limit(ddq, a)
    ratio = np.abs(ddq) * v[:, None] ** 2 / a
    np.testing.assert_allclose(ratio.max(axis=1), 1.0, rtol=1e-9)


# ---------------------------------------------------------------------- significant points
def test_significant_points_contain_minima_ends_and_grid():
    rng = np.random.default_rng(4)
    v = np.abs(np.sin(np.linspace(0, 12, 300))) + 0.05 * rng.random(300)
    v[100:104] = 0.01  # a plateau minimum
    spacing = 25
    sig = set(lookahead.significant_points(v, spacing).tolist())
    got = lookahead.significant_points(v, spacing)
    assert np.all(np.diff(got) > 0) and got.dtype.kind == "i"
    assert {0, len(v) - 1} <= sig
    assert set(range(0, len(v), spacing)) <= sig
    for k in range(1, len(v) - 1):
        if v[k] < v[k - 1] and v[k] < v[k + 1]:
            assert k in sig, k
    assert sig & set(range(100, 104))  # the plateau is represented
    # nothing else: every extra index is a (plateau-start) local minimum
    for k in sig - {0, len(v) - 1} - set(range(0, len(v), spacing)):
        assert v[k] < v[k - 1] and v[k] <= v[k + 1]


def test_significant_points_tiny():
    np.testing.assert_array_equal(lookahead.significant_points(np.array([1.0, 2.0]), 5), [0, 1])


# ---------------------------------------------------------------------- passes
@pytest.mark.parametrize("grid", ["uniform", "uneven"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_passes_respect_cap_rest_and_every_step(grid, seed):
    s = _grid(grid)
    _, dq, ddq = _joint_path(s, seed)
    a = np.array([3.0, 4.0, 5.0])
    cap = _cap(ddq, a, 1.0)
    x = _passes(s, cap, dq, ddq, a)
    assert x[0] == 0.0 and x[-1] == 0.0
    assert np.all(x >= 0.0)
    assert np.all(x <= cap * (1 + 1e-12))
    assert _violations(s, x, dq, ddq, a) == []
    assert x.max() > 0.1 * cap.max()  # it does move


@pytest.mark.parametrize("grid", ["uniform", "uneven"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_passes_are_maximal(grid, seed):
    s = _grid(grid)
    _, dq, ddq = _joint_path(s, seed)
    a = np.array([3.0, 4.0, 5.0])
    cap = _cap(ddq, a, 1.0)
    x = _passes(s, cap, dq, ddq, a)
    for k in range(1, len(s) - 1):
        if x[k] <= 0.0:
            continue
        bumped = x.copy()
        bumped[k] *= 1.01
        lo, hi = max(k - 1, 0), min(k + 2, len(s))
        local = _violations(s[lo:hi], bumped[lo:hi], dq[lo:hi], ddq[lo:hi], a)
        assert bumped[k] > cap[k] or local, f"sample {k} could be faster"
    # near the optimum found by linear programming. Not equal to it: where a joint turns
    # (q' ~ 0, |q''| 2 ds > |q'|) a step's constraint couples x_k and x_{k+1} with the same
    # sign, so the feasible set has no greatest element and the LP trades speed between
    # neighbours; the measured gain is < 2e-4 of the sum.
    best = _largest_feasible(s, dq, ddq, a, cap)
    assert _violations(s, best, dq, ddq, a * (1 + 1e-6)) == []
    assert x.sum() >= best.sum() * (1 - 1e-3)


def test_passes_give_the_greatest_profile_where_it_exists():
    """With q' of one sign and small q'' every step bounds x_{k+1} - alpha x_k: the feasible
    set is closed under max, and the passes must return its greatest element."""
    s = _grid("uneven")
    rng = np.random.default_rng(11)
    dq = np.array([0.8, -1.5, 2.0]) * (1 + 0.3 * np.sin(np.outer(s, [3.0, 5.0, 7.0])))
    ddq = rng.uniform(-0.5, 0.5, dq.shape)
    a = np.array([3.0, 4.0, 5.0])
    cap = _cap(ddq, a, 1.0)
    cap[70:80] = 0.05  # a slow stretch to decelerate into
    h2 = 2 * np.diff(s)[:, None]
    assert np.all(dq[:-1] / h2 * (ddq[:-1] - dq[:-1] / h2) < 0)
    x = _passes(s, cap, dq, ddq, a)
    best = _largest_feasible(s, dq, ddq, a, cap)
    assert _violations(s, x, dq, ddq, a) == []
    np.testing.assert_allclose(x, best, atol=1e-7)


def test_passes_with_per_sample_limits_and_end_speeds():
    s = _grid("uniform")
    _, dq, ddq = _joint_path(s, 5)
    a = np.tile([3.0, 4.0, 5.0], (len(s), 1))
    a[60:90] *= 0.3  # a stretch where the planner has tightened the limits
    cap = np.minimum(1.0, np.min(a / np.maximum(np.abs(ddq), 1e-300), axis=1))
    x = lookahead.forward_pass(s, cap, dq, ddq, a, x_start=0.04)
    x = lookahead.backward_pass(s, x, dq, ddq, a, x_end=0.01)
    assert x[0] == pytest.approx(min(0.04, cap[0]))
    assert x[-1] <= 0.01 + 1e-15
    assert np.all(x <= cap * (1 + 1e-12))
    assert _violations(s, x, dq, ddq, a) == []


def test_forward_pass_from_rest_first_step():
    s = np.linspace(0.0, 1.0, 101)
    dq = np.tile([0.5, -2.0], (101, 1))  # straight joint path: q'' = 0
    ddq = np.zeros_like(dq)
    a = np.array([1.0, 1.0])
    x = lookahead.forward_pass(s, np.full(101, 4.0), dq, ddq, a)
    # constant joint acceleration ramp of the most loaded joint: x = 2 (a / |q'|) s
    expected = np.minimum(2 * (1.0 / 2.0) * s, 4.0)
    np.testing.assert_allclose(x, expected, rtol=1e-12, atol=1e-15)


def test_passes_do_not_modify_inputs():
    s = _grid("uniform")
    _, dq, ddq = _joint_path(s, 0)
    a = np.array([3.0, 4.0, 5.0])
    cap = _cap(ddq, a, 1.0)
    copies = [arr.copy() for arr in (s, cap, dq, ddq)]
    x = lookahead.forward_pass(s, cap, dq, ddq, a)
    x_copy = x.copy()
    lookahead.backward_pass(s, x, dq, ddq, a)
    for arr, c in zip((s, cap, dq, ddq), copies, strict=True):
        np.testing.assert_array_equal(arr, c)
    np.testing.assert_array_equal(x, x_copy)


# ---------------------------------------------------------------------- the paper's rule
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_passes_never_exceed_the_cap_and_end_at_rest(seed):
    s = _grid("uniform")
    _, dq, ddq = _joint_path(s, seed)
    a = np.array([3.0, 4.0, 5.0])
    v_cap = np.sqrt(_cap(ddq, a, 1.0))
    v = lookahead.paper_passes(s, v_cap, dq, a)
    assert v[0] == 0.0 and v[-1] == 0.0
    assert np.all(v >= 0.0)
    assert np.all(v <= v_cap)
    assert v.max() > 0.1


def test_paper_passes_on_a_straight_joint_path_are_feasible_and_not_faster_than_exact():
    s = np.linspace(0.0, 1.0, 101)
    dq = np.tile([0.5, -2.0, 1.0], (101, 1))  # q'' = 0: Eq. 6 is exact here
    a = np.array([1.0, 1.5, 0.8])
    v_cap = np.full(101, 1.0)
    v_cap[40:45] = 0.2  # a slow stretch in the middle
    v = lookahead.paper_passes(s, v_cap, dq, a)
    for k in range(100):
        vbar = 0.5 * (v[k] + v[k + 1])
        dt = (s[k + 1] - s[k]) / vbar
        qdd = (dq[k + 1] * v[k + 1] - dq[k] * v[k]) / dt  # Eqs. 5, 6 by hand
        assert np.all(np.abs(qdd) <= a * (1 + 1e-9)), k
    exact = np.sqrt(_passes(s, v_cap**2, dq, np.zeros_like(dq), a))
    assert np.all(v <= exact + 1e-12)
    assert v[50] > 0.1  # it moves
