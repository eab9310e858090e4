"""The exception hierarchy: one root, one-line messages, the data as attributes."""

from __future__ import annotations

import pytest

from sprayplan import errors


@pytest.mark.parametrize(
    "cls",
    [
        errors.ScenarioError,
        errors.RobotError,
        errors.PathError,
        errors.IKError,
        errors.PlanningError,
        errors.LimitViolation,
        errors.OutputError,
    ],
)
def test_every_error_has_the_one_root(cls):
    assert issubclass(cls, errors.SprayPlanError)


def test_scenario_error_names_the_field():
    e = errors.ScenarioError("limits.speed", "fast", "must be a number [m/s]")
    assert (e.field, e.value) == ("limits.speed", "fast")
    assert str(e).startswith("limits.speed: ") and "\n" not in str(e)


def test_ik_error_message_carries_every_fact():
    e = errors.IKError(12, 0.048, 3, (2.5e-4, 1e-3), "joint limit", "joint_3", "needs 171 deg")
    msg = str(e)
    for part in ("sample 12", "0.0480 m", "waypoint 3", "joint limit", "joint_3", "0.25 mm"):
        assert part in msg, part
    assert "joint joint_3" not in msg and "\n" not in msg
    assert (e.sample_index, e.waypoint_index, e.cause, e.joint) == (12, 3, "joint limit", "joint_3")


def test_limit_violation_reports_the_ratio():
    e = errors.LimitViolation("joint_acceleration", "joint_2", 1.25, 10.5, 10.0)
    assert "ratio 1.0500" in str(e) and "joint_2" in str(e)
    assert e.value / e.limit == pytest.approx(1.05)
