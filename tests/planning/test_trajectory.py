"""Trajectory: finite differences, point-wise evaluation and the limit check."""

from __future__ import annotations

import numpy as np
import pytest

from sprayplan.errors import ScenarioError
from sprayplan.kinematics.robot import Robot
from sprayplan.planning.limits import Limits
from sprayplan.planning.trajectory import LimitCheck, Trajectory, finite_differences, position_ratio

DT = 0.01
M = 101
T_END = (M - 1) * DT
W, C2, C3, A_S = 0.7, 1.2, 0.4, 0.9  # joint 0 linear, joint 1 quadratic, joint 2 cubic; s(t)


def _synthetic() -> Trajectory:
    t = np.arange(M) * DT
    q = np.column_stack([W * t, 0.5 * C2 * t**2, C3 * t**3])
    s = 0.5 * A_S * t**2
    position = np.column_stack([s, np.zeros(M), np.zeros(M)])
    return Trajectory.from_samples(t, s, A_S * t, position, q, ("a", "b", "c"), DT)


# ---------------------------------------------------------------------- finite differences
def test_finite_differences_exact_for_polynomials():
    t = np.arange(30) * DT + 0.3
    rng = np.random.default_rng(0)
    c = rng.normal(size=5)
    # velocity: central differences are exact for quadratics (one-sided ends: for lines)
    quad = c[0] + c[1] * t + c[2] * t**2
    qd, _, _ = finite_differences(quad[:, None], DT)
    np.testing.assert_allclose(qd[1:-1, 0], c[1] + 2 * c[2] * t[1:-1], rtol=1e-9, atol=1e-9)
    line = c[0] + c[1] * t
    qd, qdd, qddd = finite_differences(line[:, None], DT)
    np.testing.assert_allclose(qd[:, 0], c[1], rtol=1e-9)
    np.testing.assert_allclose(qdd[:, 0], 0.0, atol=1e-7)
    # acceleration: the three-point second difference is exact for cubics
    cubic = quad + c[3] * t**3
    _, qdd, qddd = finite_differences(cubic[:, None], DT)
    np.testing.assert_allclose(qdd[1:-1, 0], 2 * c[2] + 6 * c[3] * t[1:-1], rtol=1e-7, atol=1e-6)
    assert qdd[0, 0] == qdd[1, 0] and qdd[-1, 0] == qdd[-2, 0]
    np.testing.assert_allclose(qddd[:, 0], 6 * c[3], rtol=1e-5)
    # jerk: the four-point third difference is exact for quartics at the mid-point between
    # samples j-1 and j, and it is stored at sample j
    quartic = cubic + c[4] * t**4
    _, _, qddd = finite_differences(quartic[:, None], DT)
    mid = t - DT / 2
    np.testing.assert_allclose(qddd[2:-1, 0], 6 * c[3] + 24 * c[4] * mid[2:-1], rtol=1e-5)
    assert qddd[0, 0] == qddd[2, 0] and qddd[1, 0] == qddd[2, 0] and qddd[-1, 0] == qddd[-2, 0]


def test_finite_differences_columns_and_short_input():
    q = np.random.default_rng(1).normal(size=(12, 4))
    qd, qdd, qddd = finite_differences(q, DT)
    for j in range(4):
        one = finite_differences(q[:, j : j + 1], DT)
        for full, single in zip((qd, qdd, qddd), one, strict=True):
            np.testing.assert_array_equal(full[:, j], single[:, 0])
    qd, qdd, qddd = finite_differences(np.array([[1.0, 2.0]]), DT)
    assert not qd.any() and not qdd.any() and not qddd.any()
    qd, qdd, qddd = finite_differences(np.array([[0.0], [0.1], [0.3]]), DT)
    np.testing.assert_allclose(qdd[:, 0], 0.1 / DT**2)
    assert not qddd.any()


# ---------------------------------------------------------------------- at_time
def test_at_time_interpolates_between_samples():
    traj = _synthetic()
    for k, w in ((10, 0.0), (10, 0.25), (57, 0.5), (99, 0.9)):
        tt = (k + w) * DT
        p = traj.at_time(tt)
        assert p.t == pytest.approx(tt)
        for name in ("q", "qd", "qdd", "qddd"):
            a = getattr(traj, name)
            np.testing.assert_allclose(getattr(p, name), (1 - w) * a[k] + w * a[k + 1], atol=1e-12)
        assert p.s == pytest.approx((1 - w) * traj.s[k] + w * traj.s[k + 1], abs=1e-12)
        assert p.v == pytest.approx((1 - w) * traj.v[k] + w * traj.v[k + 1], abs=1e-12)


def test_at_time_clamps_outside_the_trajectory():
    traj = _synthetic()
    before, after = traj.at_time(-3.0), traj.at_time(T_END + 5.0)
    assert before.t == 0.0 and after.t == pytest.approx(T_END)
    np.testing.assert_array_equal(before.q, traj.q[0])
    np.testing.assert_allclose(after.q, traj.q[-1], atol=1e-12)
    np.testing.assert_allclose(after.qddd, traj.qddd[-1], atol=1e-9)
    assert after.s == pytest.approx(traj.s[-1])
    exact = traj.at_time(T_END)
    np.testing.assert_allclose(exact.q, traj.q[-1], atol=1e-12)


def test_duration_and_length():
    traj = _synthetic()
    assert traj.duration == pytest.approx(T_END)
    assert traj.length == pytest.approx(0.5 * A_S * T_END**2)


# ---------------------------------------------------------------------- check
def test_check_ratios_against_hand_computed_maxima():
    traj = _synthetic()
    v_lim = np.array([1.0, 2.0, 1.5])
    a_lim = np.array([1.0, 3.0, 4.0])
    j_lim = np.array([1.0, 1.0, 2.0])
    speed = 0.8
    limits = Limits(speed, a_lim, v_lim, j_lim)
    c = traj.check(limits)
    # max |velocity|: forward difference of the last step, (q(T) - q(T - dt)) / dt
    vel = np.array([W, C2 * (T_END - DT / 2), C3 * (3 * T_END**2 - 3 * T_END * DT + DT**2)])
    acc = np.array([0.0, C2, 6 * C3 * (T_END - DT)])  # second difference, last interior sample
    jerk = np.array([0.0, 0.0, 6 * C3])
    np.testing.assert_allclose(c.joint_velocity, vel / v_lim, rtol=1e-9)
    np.testing.assert_allclose(c.joint_acceleration, acc / a_lim, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(c.joint_jerk, jerk / j_lim, rtol=1e-5, atol=1e-5)
    assert c.speed == pytest.approx(A_S * (T_END - DT / 2) / speed, rel=1e-9)
    ratios = np.concatenate([vel / v_lim, acc / a_lim, jerk / j_lim, [c.speed]])
    assert c.worst == pytest.approx(ratios.max(), rel=1e-5)
    assert c.ok() == (ratios.max() <= 1.0)
    assert not c.ok()  # joint c's velocity ratio is 0.8 ... its jerk 1.2
    # the worst velocity is at the end of the motion
    assert c.worst_time["joint_velocity"] >= T_END - DT - 1e-12
    assert c.worst_time["speed"] >= T_END - DT - 1e-12


def test_check_ok_when_within_limits_and_no_jerk_limit():
    traj = _synthetic()
    limits = Limits(1.0, np.array([10.0, 10.0, 10.0]), np.array([10.0, 10.0, 10.0]))
    c = traj.check(limits)
    assert c.joint_jerk is None
    assert c.ok() and c.worst < 1.0


def test_check_uses_forward_kinematics_when_given_a_robot():
    robot = Robot.builtin("painter6")
    t = np.arange(50) * DT
    q = robot.home + np.outer(np.sin(t), [0.2, -0.1, 0.15, 0.3, -0.2, 0.4])
    pos = robot.fk_positions(q)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    traj = Trajectory.from_samples(
        t, s, np.gradient(s, DT), np.zeros_like(pos), q, robot.joint_names, DT
    )
    fk = np.array([robot.fk(qk).translation for qk in q])
    expected = np.linalg.norm(np.diff(fk, axis=0), axis=1) / DT
    sp = traj.tcp_speed(robot)
    np.testing.assert_allclose(sp[:-1], expected, rtol=1e-9)
    assert sp[-1] == sp[-2]
    limits = Limits.for_robot(robot, 0.5, 10.0)
    assert traj.check(limits, robot).speed == pytest.approx(expected.max() / 0.5, rel=1e-9)
    assert traj.check(limits).speed == 0.0  # nominal positions given as zeros: no motion


# ---------------------------------------------------------------------- fraction at speed
def test_fraction_at_speed_uniform_steps():
    s = np.linspace(0.0, 1.0, 101)
    v = np.full(101, 0.5)
    v[20:80] = 1.0  # steps 20..78 have both ends at full speed
    traj = Trajectory.from_samples(s, s, v, np.zeros((101, 3)), np.zeros((101, 1)), ("j",), 0.01)
    assert traj.fraction_at_speed(1.0) == pytest.approx(59 / 100)
    assert traj.fraction_at_speed(1.0, level=0.75) == pytest.approx(61 / 100)
    assert traj.fraction_at_speed(2.0) == 0.0


def test_fraction_at_speed_weights_by_distance():
    s = np.array([0.0, 0.1, 0.2, 1.0])  # the fast step is the long one
    v = np.array([0.0, 0.2, 1.0, 1.0])
    traj = Trajectory.from_samples(
        np.arange(4.0), s, v, np.zeros((4, 3)), np.zeros((4, 1)), ("j",), 1.0
    )
    assert traj.fraction_at_speed(1.0) == pytest.approx(0.8)


# ---------------------------------------------------------------------- joint positions
def test_position_ratio_is_one_on_a_limit():
    lower, upper = np.array([-1.0, 0.0, -np.inf, 0.5]), np.array([3.0, 2.0, np.inf, 0.5])
    q = np.array(
        [
            [1.0, 1.0, 5.0, 0.5],  # mid-range, anything for an unbounded joint, a fixed one
            [3.0, 0.0, -5.0, 0.5],  # on a limit
            [3.2, 2.5, 0.0, 0.6],  # beyond: by a tenth / a quarter of the half range
        ]
    )
    ratio = position_ratio(q, lower, upper)
    np.testing.assert_allclose(ratio[:2, :2], [[0.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(ratio[2, :2], [1.1, 1.5])
    np.testing.assert_array_equal(ratio[:, 2], 0.0)
    np.testing.assert_array_equal(ratio[:, 3], [0.0, 0.0, np.inf])


def test_check_measures_positions_on_every_output_sample():
    """The worst position is between where an IK sample would be: every sample counts."""
    traj = _synthetic()  # joint c = C3 t^3 reaches 0.4 at t = 1
    top = C3 * (T_END - DT) ** 3  # the last-but-one sample
    lower, upper = np.array([-1.0, -1.0, -top]), np.array([1.0, 1.0, top])
    limits = Limits(1.0, np.full(3, 100.0), np.full(3, 100.0), None, lower, upper)
    c = traj.check(limits)
    assert c.joint_position is not None
    np.testing.assert_allclose(c.joint_position[:2], np.abs(traj.q[:, :2]).max(axis=0))
    assert c.joint_position[2] == pytest.approx(C3 * T_END**3 / top)
    assert c.worst == pytest.approx(c.joint_position[2]) and not c.ok()
    assert c.worst_time["joint_position"] == pytest.approx(T_END)
    assert Limits(1.0, np.ones(3), np.ones(3)).joint_lower is None
    assert traj.check(Limits(1.0, np.full(3, 100.0), np.full(3, 100.0))).joint_position is None


def test_limits_for_robot_carry_its_position_limits():
    robot = Robot.builtin("painter6")
    lim = Limits.for_robot(robot, 1.0, 5.0)
    np.testing.assert_array_equal(lim.joint_lower, robot.q_lower)
    np.testing.assert_array_equal(lim.joint_upper, robot.q_upper)
    assert not lim.joint_lower.flags.writeable
    with pytest.raises(ScenarioError, match="joint_upper"):
        Limits(1.0, np.ones(2), np.ones(2), None, np.zeros(2), None)
    with pytest.raises(ScenarioError, match="joint 2: lower limit 1.0 above upper 0.0"):
        Limits(1.0, np.ones(2), np.ones(2), None, np.array([0.0, 1.0]), np.zeros(2))


def test_limit_check_built_positionally_has_no_position_ratio():
    """Callers that build a LimitCheck with its first five fields keep working."""
    c = LimitCheck(np.array([0.5]), np.array([0.9]), None, 0.8, {})
    assert c.joint_position is None and c.worst == pytest.approx(0.9)
