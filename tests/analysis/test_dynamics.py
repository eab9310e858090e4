"""Inverse dynamics along a trajectory, against independent computations."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sprayplan.analysis.dynamics import gravity_torques, inertia_note, joint_torques
from sprayplan.kinematics.robot import Robot
from sprayplan.planning.trajectory import Trajectory


@pytest.fixture(scope="module")
def robot():
    return Robot.builtin("painter6")


def _trajectory(robot, q: np.ndarray, dt: float) -> Trajectory:
    t = np.arange(len(q)) * dt
    zeros = np.zeros(len(q))
    return Trajectory.from_samples(t, zeros, zeros, np.zeros((len(q), 3)), q, robot.joint_names, dt)


def _swing(robot, m: int = 400, dt: float = 0.004) -> Trajectory:
    t = np.arange(m) * dt
    amp = np.array([0.4, 0.2, 0.3, 0.8, 0.6, 1.0])
    q = robot.home + amp * np.sin(2 * np.pi * 0.8 * t[:, None] + np.arange(6))
    return _trajectory(robot, q, dt)


def test_at_rest_the_torque_is_gravity(robot):
    q = np.tile(robot.home + np.radians([10, 20, -15, 30, 40, -20]), (20, 1))
    prof = joint_torques(robot, _trajectory(robot, q, 0.004))
    np.testing.assert_allclose(prof.tau, prof.tau_gravity, atol=1e-9)
    np.testing.assert_allclose(prof.rms_dynamic, 0.0, atol=1e-9)
    # the shoulder holds the arm: a large gravity torque, not zero
    assert abs(prof.tau_gravity[0, 1]) > 100.0


def test_gravity_is_the_gradient_of_potential_energy(robot):
    rng = np.random.default_rng(3)
    model, data = robot.model, robot.new_data()
    h = 1e-6
    for _ in range(5):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        grad = np.empty(robot.n_joints)
        for j in range(robot.n_joints):
            e = np.zeros(robot.n_joints)
            e[j] = h
            grad[j] = (
                pin.computePotentialEnergy(model, data, q + e)
                - pin.computePotentialEnergy(model, data, q - e)
            ) / (2 * h)
        np.testing.assert_allclose(gravity_torques(robot, q), grad, rtol=1e-5, atol=1e-4)


def test_torques_match_mass_matrix_and_nonlinear_effects(robot):
    traj = _swing(robot)
    prof = joint_torques(robot, traj)
    model, data = robot.model, robot.new_data()
    for k in (3, 150, 311):
        q, qd, qdd = traj.q[k], traj.qd[k], traj.qdd[k]
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        expected = M @ qdd + pin.nonLinearEffects(model, data, q, qd)
        np.testing.assert_allclose(prof.tau[k], expected, rtol=1e-8, atol=1e-6)
    assert np.max(np.abs(prof.tau_dynamic)) > 1.0  # the swing is not quasi-static


_ONE_LINK = """<robot name="one_link">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="{half} 0 0"/>
      <mass value="{m}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="{izz}"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def one_link(tmp_path_factory):
    """One joint about the vertical axis: gravity does no work, tau = (I_c + m r^2) qdd."""
    file = tmp_path_factory.mktemp("urdf") / "one_link.urdf"
    file.write_text(_ONE_LINK.format(half=0.4, m=3.0, izz=0.05))
    return Robot.from_urdf(file, "arm")


def test_single_link_inertia_by_hand(one_link):
    dt = 0.01
    t = np.arange(50) * dt
    q = (0.5 * 2.0 * t**2)[:, None]  # constant 2 rad/s^2 from rest
    prof = joint_torques(one_link, _trajectory(one_link, q, dt))
    inertia = 0.05 + 3.0 * 0.4**2
    np.testing.assert_allclose(prof.tau[5:-5, 0], inertia * 2.0, rtol=1e-9)
    np.testing.assert_allclose(prof.tau_gravity, 0.0, atol=1e-12)


def test_rms_and_peak_of_a_sine_swing_by_hand(one_link):
    # q = A sin(w t) about the vertical axis: tau = -I A w^2 sin(w t), no gravity torque, so
    # over whole periods RMS = I A w^2 / sqrt(2) and peak = I A w^2 (the sampled sine's
    # peak is exact: the period holds a multiple of 4 samples)
    amp, freq, dt = 0.3, 2.0, 0.001
    w = 2 * np.pi * freq
    t = np.arange(int(round(4 / freq / dt)) + 1) * dt  # four periods, both ends included
    q = (amp * np.sin(w * t))[:, None]
    prof = joint_torques(one_link, _trajectory(one_link, q, dt))
    inertia = 0.05 + 3.0 * 0.4**2
    # the finite-difference acceleration of a sampled sine is w^2 (sinc-like) times smaller
    w2 = (2 - 2 * np.cos(w * dt)) / dt**2
    interior = prof.tau[1:-1, 0]
    np.testing.assert_allclose(np.max(np.abs(interior)), inertia * amp * w2, rtol=1e-9)
    inner = slice(1, len(t) - 1)
    expected_rms = inertia * amp * w2 * np.sqrt(np.mean(np.sin(w * t[inner]) ** 2))
    assert abs(np.sqrt(np.mean(interior**2)) - expected_rms) < 1e-9 * expected_rms
    assert abs(prof.rms[0] - inertia * amp * w2 / np.sqrt(2)) < 0.01 * prof.rms[0]
    assert abs(prof.peak[0] - inertia * amp * w2) < 1e-9 * prof.peak[0]
    assert prof.tau.shape == (len(t), 1) and prof.joint_names == one_link.joint_names


def test_the_note_says_painter6_inertias_are_estimates(robot, one_link):
    assert "estimate" in joint_torques(robot, _swing(robot, 10)).note
    assert "estimate" in inertia_note(robot)
    assert "estimate" not in inertia_note(one_link)
