"""Motor torques: reflected rotor inertia, friction and gear ratio, against hand computations."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from sprayplan.analysis.dynamics import gravity_torques, joint_torques
from sprayplan.analysis.motor import (
    INERTIA_FACTORS,
    PAINTER6_MOTOR,
    MotorModel,
    armature_model,
    motor_for,
    motor_torques,
    read_motor,
    reduction_sweep,
    rms_reduction,
)
from sprayplan.errors import ScenarioError
from sprayplan.kinematics.robot import Robot
from sprayplan.kinematics.robots import urdf_path
from sprayplan.planning.trajectory import Trajectory
from sprayplan.yamldoc import Reader, read_document

_ONE_JOINT = """<robot name="one_joint">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="{r} 0 0"/>
      <mass value="{m}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="{i_c}" iyz="0" izz="{i_c}"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="{axis}"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/>
  </joint>
</robot>
"""
MASS, RADIUS, I_C = 3.0, 0.4, 0.05
LINK_INERTIA = I_C + MASS * RADIUS**2  # about the joint axis [kg m^2]


def _one_joint(tmp_path, axis: str) -> Robot:
    file = tmp_path / f"one_joint_{axis.replace(' ', '')}.urdf"
    file.write_text(_ONE_JOINT.format(r=RADIUS, m=MASS, i_c=I_C, axis=axis))
    return Robot.from_urdf(file, "arm")


@pytest.fixture
def vertical(tmp_path):
    """One joint about the vertical axis: no gravity torque, tau_link = LINK_INERTIA qdd."""
    return _one_joint(tmp_path, "0 0 1")


@pytest.fixture
def horizontal(tmp_path):
    """One joint about a horizontal axis: tau_link at rest = m g r cos(q) (sign by pinocchio)."""
    return _one_joint(tmp_path, "0 1 0")


@pytest.fixture(scope="module")
def painter6():
    return Robot.builtin("painter6")


def _trajectory(robot: Robot, q: np.ndarray, dt: float) -> Trajectory:
    m = len(q)
    zeros = np.zeros(m)
    return Trajectory.from_samples(
        np.arange(m) * dt, zeros, zeros, np.zeros((m, 3)), q, robot.joint_names, dt
    )


def _swing(robot: Robot, amp: float = 0.6, freq: float = 1.5, dt: float = 0.002) -> Trajectory:
    t = np.arange(int(round(2 / freq / dt)) + 1) * dt
    return _trajectory(robot, (amp * np.sin(2 * np.pi * freq * t))[:, None], dt)


def test_armature_and_friction_by_hand_on_one_joint(vertical):
    motor = MotorModel.uniform(
        1, gear_ratio=80.0, rotor_inertia=2e-4, viscous=3.0, coulomb=1.5, efficiency=0.9
    )
    traj = _swing(vertical)
    prof = motor_torques(vertical, traj, motor)
    qd, qdd = traj.qd[:, 0], traj.qdd[:, 0]
    armature = 2e-4 * 80.0**2  # I_m N^2 = 1.28 kg m^2, larger than the link's 0.53
    friction = 3.0 * qd + 1.5 * np.tanh(qd / 0.01)
    link = LINK_INERTIA * qdd
    np.testing.assert_allclose(prof.tau_link[:, 0], link, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(prof.tau_armature[:, 0], armature * qdd, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(prof.tau_friction[:, 0], friction, rtol=1e-12, atol=1e-12)
    expected = (link + armature * qdd + friction) / (80.0 * 0.9)
    np.testing.assert_allclose(prof.tau[:, 0], expected, rtol=1e-9, atol=1e-12)
    assert prof.rms[0] == pytest.approx(np.sqrt(np.mean(expected**2)), rel=1e-12)
    assert prof.peak[0] == pytest.approx(np.max(np.abs(expected)), rel=1e-12)
    # the terms are not negligible: each changes the motor torque
    assert np.max(np.abs(armature * qdd)) > np.max(np.abs(link))
    assert np.max(np.abs(friction)) > 1.0


def test_pinocchio_armature_is_reflected_inertia_times_acceleration(vertical, painter6):
    motor = MotorModel.uniform(1, gear_ratio=50.0, rotor_inertia=1e-3)
    model = armature_model(vertical, motor)
    np.testing.assert_allclose(model.armature, [2.5])
    assert np.all(np.asarray(vertical.model.armature) == 0.0)  # the robot is untouched
    big = armature_model(painter6, PAINTER6_MOTOR)
    np.testing.assert_allclose(
        big.armature, PAINTER6_MOTOR.rotor_inertia * PAINTER6_MOTOR.gear_ratio**2
    )
    assert np.all(np.asarray(painter6.model.armature) == 0.0)


def test_at_rest_motor_torque_is_gravity_over_the_gear_ratio(painter6, horizontal):
    q = painter6.home + np.radians([10, 20, -15, 30, 40, -20])
    traj = _trajectory(painter6, np.tile(q, (25, 1)), 0.004)
    prof = motor_torques(painter6, traj, PAINTER6_MOTOR)
    expected = gravity_torques(painter6, q) / PAINTER6_MOTOR.gear_ratio
    np.testing.assert_allclose(prof.tau, np.tile(expected, (25, 1)), rtol=0, atol=1e-9)
    assert np.all(prof.tau_friction == 0.0)  # smoothed Coulomb friction is zero at rest
    assert np.all(prof.tau_armature == 0.0)
    assert abs(expected[1]) > 1.0  # the shoulder motor holds the arm
    # one joint about a horizontal axis: m g r cos(q) / N by hand
    motor = MotorModel.uniform(1, gear_ratio=120.0, rotor_inertia=1e-3, viscous=2, coulomb=5)
    for angle in (0.0, 0.7, -1.2):
        one = motor_torques(
            horizontal, _trajectory(horizontal, np.full((5, 1), angle), 0.01), motor
        )
        hand = MASS * 9.81 * RADIUS * np.cos(angle) / 120.0
        np.testing.assert_allclose(np.abs(one.tau[:, 0]), abs(hand), rtol=1e-6, atol=1e-9)


def test_coulomb_friction_is_smoothed_sign(vertical):
    motor = MotorModel.uniform(1, gear_ratio=10.0, rotor_inertia=0.0, coulomb=4.0)
    qd = np.array([[-1.0], [-0.05], [-1e-9], [0.0], [1e-9], [0.05], [1.0]])
    f = motor.friction(qd)[:, 0]
    assert f[3] == 0.0
    assert abs(f[2]) < 1e-6 and abs(f[4]) < 1e-6
    np.testing.assert_allclose(f[[0, 1, 5, 6]], [-4.0, -4.0, 4.0, 4.0], rtol=1e-4)
    assert np.all(np.diff(f) >= 0)


def test_the_sweep_reuses_the_parts_exactly(painter6):
    t = np.arange(300) * 0.004
    amp = np.array([0.4, 0.2, 0.3, 0.8, 0.6, 1.0])
    q = painter6.home + amp * np.sin(2 * np.pi * 0.8 * t[:, None] + np.arange(6))
    traj = _trajectory(painter6, q, 0.004)
    prof = motor_torques(painter6, traj, PAINTER6_MOTOR)
    for factor in (0.0, 2.5):
        again = motor_torques(painter6, traj, PAINTER6_MOTOR.scaled(factor))
        np.testing.assert_allclose(prof.rms_at(factor), again.rms, rtol=1e-10)
        np.testing.assert_allclose(prof.motor_torque_at(factor), again.tau, rtol=1e-9, atol=1e-9)
    link = joint_torques(painter6, traj)
    no_friction = prof.rms_at(0.0, friction=False) * PAINTER6_MOTOR.gear_ratio
    np.testing.assert_allclose(no_friction, link.rms, rtol=1e-10)


def test_gear_ratio_and_efficiency_change_no_ratio_between_methods(vertical):
    base = MotorModel.uniform(1, gear_ratio=80.0, rotor_inertia=2e-4, viscous=3.0, coulomb=1.5)
    # the same reflected inertia I_m N^2 through another ratio and a lossy gearbox
    other = MotorModel.uniform(
        1, gear_ratio=160.0, rotor_inertia=5e-5, viscous=3.0, coulomb=1.5, efficiency=0.7
    )
    slow, fast = _swing(vertical, freq=1.0), _swing(vertical, freq=1.6)
    red = rms_reduction(motor_torques(vertical, slow, base), motor_torques(vertical, fast, base))
    red2 = rms_reduction(motor_torques(vertical, slow, other), motor_torques(vertical, fast, other))
    np.testing.assert_allclose(red, red2, rtol=1e-10)
    assert red[0] > 0.3  # the slower swing needs much less torque


def test_reduction_sweep_shape_and_values(vertical):
    motor = MotorModel.uniform(1, gear_ratio=80.0, rotor_inertia=2e-4, coulomb=1.0)
    a = motor_torques(vertical, _swing(vertical, freq=1.0), motor)
    b = motor_torques(vertical, _swing(vertical, freq=1.6), motor)
    sweep = reduction_sweep("slow", a, {"fast": b})
    assert sweep.factors[0] == 0.0 and sweep.factors[-1] == 3.0 and len(sweep.factors) == 13
    assert tuple(sweep.factors) == INERTIA_FACTORS
    assert sweep.reductions["fast"].shape == (13, 1)
    for k, f in enumerate(sweep.factors[::4]):  # a fresh inverse dynamics, rotor inertia x f
        fa = motor_torques(vertical, _swing(vertical, freq=1.0), motor.scaled(f)).tau[:, 0]
        fb = motor_torques(vertical, _swing(vertical, freq=1.6), motor.scaled(f)).tau[:, 0]
        want = 1.0 - np.sqrt(np.mean(fa**2) / np.mean(fb**2))
        assert sweep.reductions["fast"][4 * k, 0] == pytest.approx(want, rel=1e-9, abs=1e-12)
    # more reflected inertia: the torque is more inertial, the reduction tends to the
    # acceleration ratio; friction (the same for both) dilutes it less
    assert np.all(np.diff(sweep.reductions["fast"][:, 0]) > 0)


def test_painter6_motor_model_matches_its_documentation(painter6):
    m = PAINTER6_MOTOR
    assert m.estimated and "estimate" in m.note
    assert m.n_joints == painter6.n_joints
    rpm = m.gear_ratio * painter6.qd_max * 60 / (2 * np.pi)
    assert np.all((rpm > 2990) & (rpm < 3400))  # 3000-3400 rpm at every motor
    effort = np.array(painter6.model.effortLimit)
    np.testing.assert_allclose(m.coulomb, 0.02 * effort, rtol=1e-9)
    np.testing.assert_allclose(m.viscous * painter6.qd_max, 0.02 * effort, rtol=0.02)
    np.testing.assert_allclose(m.armature[:3], [27.0, 36.0, 13.52], rtol=1e-3)
    assert np.all(m.efficiency == 1.0)
    with pytest.raises(ValueError):
        m.gear_ratio[0] = 1.0  # read-only


def test_motor_for_builtin_only(painter6, vertical, tmp_path):
    assert motor_for(painter6) is PAINTER6_MOTOR
    assert motor_for(vertical) is None
    copy = tmp_path / "painter6.urdf"
    shutil.copy(urdf_path("painter6"), copy)
    assert motor_for(Robot.from_urdf(copy, "gun_tip")) is None  # same name, not the built-in


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"gear_ratio": 0.0}, "motor.gear_ratio"),
        ({"rotor_inertia": -1e-3}, "motor.rotor_inertia"),
        ({"viscous": [1.0, -1.0]}, "motor.viscous"),
        ({"efficiency": 1.2}, "motor.efficiency"),
        ({"coulomb": [1.0, 2.0, 3.0]}, "motor.coulomb"),
        ({"rotor_inertia": float("nan")}, "motor.rotor_inertia"),
    ],
)
def test_motor_model_rejects_bad_values(kwargs, field):
    args = {"gear_ratio": 100.0, "rotor_inertia": 1e-3, **kwargs}
    with pytest.raises(ScenarioError) as err:
        MotorModel.uniform(2, **args)
    assert err.value.field == field


def test_motor_model_needs_one_value_per_joint(painter6):
    with pytest.raises(ScenarioError, match="6"):
        MotorModel.uniform(2, 100.0, 1e-3).check_robot(painter6)


def _read(tmp_path, text: str, robot: Robot) -> MotorModel:
    file = tmp_path / "motor.yaml"
    file.write_text(text)
    data, node = read_document(file)
    return read_motor(Reader(node), data["motor"], robot)


def test_read_motor_block(tmp_path, painter6):
    text = (
        "motor:\n"
        "  gear_ratio: [150, 150, 130, 50, 45, 40]\n"
        "  rotor_inertia: 1.0e-3\n"
        "  viscous: [50, 80, 40, 2, 1.5, 1]\n"
        "  coulomb: 0\n"
    )
    m = _read(tmp_path, text, painter6)
    np.testing.assert_allclose(m.gear_ratio, [150, 150, 130, 50, 45, 40])
    np.testing.assert_allclose(m.rotor_inertia, 1e-3)
    np.testing.assert_allclose(m.viscous, [50, 80, 40, 2, 1.5, 1])
    np.testing.assert_allclose(m.coulomb, 0.0)
    np.testing.assert_allclose(m.efficiency, 1.0)
    assert not m.estimated and "scenario" in m.note
    minimal = _read(tmp_path, "motor: {gear_ratio: 100, rotor_inertia: 0}\n", painter6)
    np.testing.assert_allclose(minimal.viscous, 0.0)


@pytest.mark.parametrize(
    ("block", "field", "words"),
    [
        ("{rotor_inertia: 1.0e-3}", "motor.gear_ratio", "required"),
        ("{gear_ratio: 100}", "motor.rotor_inertia", "required"),
        ("{gear_ratio: 100, rotor_inertia: 1.0e-3, inertia: 2}", "motor.inertia", "valid fields"),
        ("{gear_ratio: [100, 100], rotor_inertia: 1.0e-3}", "motor.gear_ratio", "6 values"),
        ("{gear_ratio: 100, rotor_inertia: -1.0e-3}", "motor.rotor_inertia", ">= 0"),
        (
            "{gear_ratio: 100, rotor_inertia: 0, coulomb: [1, 1, 1, 1, 1, -1]}",
            "motor.coulomb[5]",
            ">= 0",
        ),
        ("{gear_ratio: 100, rotor_inertia: 0, viscous: fast}", "motor.viscous", "number"),
        ("{gear_ratio: 100, rotor_inertia: 0, efficiency: 1.5}", "motor.efficiency", "(0, 1]"),
        ("{gear_ratio: -3, rotor_inertia: 0}", "motor.gear_ratio", "> 0"),
        ("[1, 2]", "motor", "mapping"),
    ],
)
def test_read_motor_errors_name_the_field(tmp_path, painter6, block, field, words):
    with pytest.raises(ScenarioError) as err:
        _read(tmp_path, f"# a motor block\nmotor: {block}\n", painter6)
    assert err.value.field == field
    assert words in str(err.value)
    assert "line 2" in str(err.value)


def test_a_scenario_motor_block_reaches_the_scenario(write_scenario, stroke_scenario):
    from sprayplan.scenario import load_scenario

    stroke_scenario["motor"] = {
        "gear_ratio": [100, 100, 80, 50, 50, 40],
        "rotor_inertia": 1e-3,
        "viscous": 0.0,
        "coulomb": 0.0,
    }
    sc = load_scenario(write_scenario(stroke_scenario))
    assert sc.motor is not None
    np.testing.assert_allclose(sc.motor.gear_ratio, [100, 100, 80, 50, 50, 40])
    np.testing.assert_allclose(sc.motor.rotor_inertia, 1e-3)
    stroke_scenario["motor"]["gear_ratio"] = [100, 100]
    with pytest.raises(ScenarioError) as info:
        load_scenario(write_scenario(stroke_scenario))
    assert info.value.field == "motor.gear_ratio"
