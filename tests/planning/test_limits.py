"""Limits: broadcasting, validation with named fields, read-only storage."""

from __future__ import annotations

import numpy as np
import pytest

from sprayplan.errors import ScenarioError
from sprayplan.kinematics.robot import Robot
from sprayplan.planning.limits import Limits


@pytest.fixture(scope="module")
def robot():
    return Robot.builtin("painter6")


def test_scalars_broadcast_to_every_joint(robot):
    lim = Limits.for_robot(robot, 1.0, 9.4, 2.0, 150.0)
    assert lim.n_joints == robot.n_joints == 6
    np.testing.assert_array_equal(lim.joint_acceleration, np.full(6, 9.4))
    np.testing.assert_array_equal(lim.joint_velocity, np.full(6, 2.0))
    np.testing.assert_array_equal(lim.joint_jerk, np.full(6, 150.0))
    assert lim.speed == 1.0


def test_velocity_defaults_to_the_robots(robot):
    lim = Limits.for_robot(robot, 1.0, [1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(lim.joint_velocity, robot.qd_max)
    np.testing.assert_array_equal(lim.joint_acceleration, [1, 2, 3, 4, 5, 6])
    assert lim.joint_jerk is None


def test_direct_construction_per_joint_arrays():
    lim = Limits(0.5, np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, np.inf]))
    assert lim.n_joints == 3
    assert lim.joint_velocity[2] == np.inf  # no velocity limit on that joint


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"joint_acceleration": [1.0, 2.0, 3.0]}, "joint_acceleration"),
        ({"joint_acceleration": 1.0, "joint_velocity": [1.0] * 7}, "joint_velocity"),
        ({"joint_acceleration": 1.0, "joint_jerk": [1.0, 2.0]}, "joint_jerk"),
    ],
)
def test_wrong_length_names_the_expected_joint_count(robot, kwargs, field):
    with pytest.raises(ScenarioError) as err:
        Limits.for_robot(robot, 1.0, **kwargs)
    assert err.value.field == field
    assert "6" in err.value.reason
    assert str(err.value).startswith(field)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("field", ["joint_acceleration", "joint_jerk"])
def test_non_positive_or_non_finite_rejected(robot, field, bad):
    values = {"joint_acceleration": np.full(6, 5.0), "joint_jerk": np.full(6, 50.0)}
    values[field] = values[field].copy()
    values[field][3] = bad
    with pytest.raises(ScenarioError) as err:
        Limits.for_robot(robot, 1.0, values["joint_acceleration"], None, values["joint_jerk"])
    assert err.value.field == field
    assert "joint 4" in err.value.reason


@pytest.mark.parametrize("bad", [0.0, -2.0, np.nan, -np.inf])
def test_joint_velocity_rejected_but_inf_allowed(robot, bad):
    with pytest.raises(ScenarioError) as err:
        Limits.for_robot(robot, 1.0, 5.0, [1.0, 1.0, bad, 1.0, 1.0, 1.0])
    assert err.value.field == "joint_velocity"
    assert "joint 3" in err.value.reason
    lim = Limits.for_robot(robot, 1.0, 5.0, [1.0, 1.0, np.inf, 1.0, 1.0, 1.0])
    assert lim.joint_velocity[2] == np.inf


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf, "fast", None])
def test_bad_speed_rejected(robot, bad):
    with pytest.raises(ScenarioError) as err:
        Limits.for_robot(robot, bad, 5.0)
    assert err.value.field == "speed"
    with pytest.raises(ScenarioError) as err:
        Limits(bad, np.ones(3), np.ones(3))
    assert err.value.field == "speed"


def test_arrays_are_read_only_and_copied(robot):
    acc = np.full(6, 5.0)
    lim = Limits.for_robot(robot, 1.0, acc, None, np.full(6, 100.0))
    for name in ("joint_acceleration", "joint_velocity", "joint_jerk"):
        arr = getattr(lim, name)
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 1.0
    acc[0] = 99.0  # the caller's array is not shared
    assert lim.joint_acceleration[0] == 5.0
    direct = Limits(1.0, np.ones(2), np.ones(2), np.ones(2))
    assert not direct.joint_acceleration.flags.writeable
    assert not direct.joint_jerk.flags.writeable
    with pytest.raises(AttributeError):
        direct.speed = 2.0  # frozen


@pytest.mark.parametrize("speed", [np.float32(1.0), np.int64(1)])
def test_numpy_scalar_speed_is_accepted(robot, speed):
    assert Limits.for_robot(robot, speed, 5.0).speed == 1.0
