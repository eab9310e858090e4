"""Scenario files: every field read, checked and converted to SI units."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest
import yaml
from conftest import PAPER
from scipy.spatial.transform import Rotation

from sprayplan.errors import RobotError, ScenarioError
from sprayplan.kinematics.robots import urdf_text
from sprayplan.planning.results import Method
from sprayplan.scenario import check_timing, load_scenario, plan_scenario
from sprayplan.yamldoc import Reader


@pytest.fixture(scope="module")
def stroke_plan(tmp_path_factory):
    """The small stroke scenario, planned once for the module."""
    from conftest import STROKE

    path = tmp_path_factory.mktemp("stroke") / "stroke.yaml"
    path.write_text(yaml.safe_dump(STROKE))
    return plan_scenario(load_scenario(path))


# ---------------------------------------------------------------------- loading
def test_paper_scenario_in_si_units():
    raw = yaml.safe_load(PAPER.read_text())
    sc = load_scenario(PAPER)

    assert sc.name == "paper_experiment"
    assert sc.robot.name == "painter6"
    assert len(sc.path.positions) == 17
    np.testing.assert_array_equal(sc.path.positions, [w["xyz"] for w in raw["path"]["waypoints"]])
    expected = Rotation.from_euler("xyz", [0, 90, 0], degrees=True).as_matrix()
    np.testing.assert_allclose(sc.path.rotations.as_matrix(), [expected] * 17, atol=1e-12)
    assert sc.limits.speed == 1.0
    np.testing.assert_allclose(sc.limits.joint_acceleration, np.full(6, np.radians(540)))
    np.testing.assert_array_equal(sc.limits.joint_velocity, sc.robot.qd_max)
    assert sc.limits.joint_jerk is None
    np.testing.assert_allclose(sc.seed_q, np.radians(raw["seed_q_deg"]))
    assert sc.settings.sample_time == raw["sample_time"]
    assert sc.settings.output_dt == raw["output_dt"]
    assert sc.method == "lookahead" and sc.settings.method is Method.LOOKAHEAD


def test_per_joint_limits_and_degrees(write_scenario, stroke_scenario):
    acc = [100, 200, 300, 400, 500, 600]
    vel = [50, 60, 70, 80, 90, 100]
    stroke_scenario["limits"].update(
        joint_acceleration_deg=acc, joint_velocity_deg=vel, joint_jerk_deg=9000
    )
    sc = load_scenario(write_scenario(stroke_scenario))

    np.testing.assert_allclose(sc.limits.joint_acceleration, np.radians(acc), rtol=1e-15)
    np.testing.assert_allclose(sc.limits.joint_velocity, np.radians(vel), rtol=1e-15)
    np.testing.assert_allclose(sc.limits.joint_jerk, np.full(6, np.radians(9000)), rtol=1e-15)


def test_exponent_without_dot_is_a_number(write_scenario, stroke_scenario):
    text = yaml.safe_dump(stroke_scenario).replace("sample_time: 0.004", "sample_time: 2e-3")
    assert "2e-3" in text
    assert load_scenario(write_scenario(text)).settings.sample_time == 0.002


def test_quaternion_wxyz_matches_rpy(write_scenario, stroke_scenario):
    wps = stroke_scenario["path"]["waypoints"]
    half = float(np.sqrt(0.5))
    wps[1] = {"xyz": wps[1]["xyz"], "quat_wxyz": [half, 0.0, half, 0.0]}  # 90 deg about y
    sc = load_scenario(write_scenario(stroke_scenario))

    np.testing.assert_allclose(
        sc.path.rotations[1].as_matrix(), sc.path.rotations[0].as_matrix(), atol=1e-12
    )


def test_non_unit_quaternion_is_normalised_with_a_warning(write_scenario, stroke_scenario):
    wps = stroke_scenario["path"]["waypoints"]
    wps[0] = {"xyz": wps[0]["xyz"], "quat_wxyz": [0.0, 0.0, 2.0, 0.0]}  # 180 deg about y
    with pytest.warns(UserWarning, match=r"path\.waypoints\[0\]\.quat_wxyz.*norm 2"):
        sc = load_scenario(write_scenario(stroke_scenario))

    np.testing.assert_allclose(
        sc.path.rotations[0].as_matrix(), np.diag([-1.0, 1.0, -1.0]), atol=1e-12
    )


def test_repeated_waypoint_dropped_with_its_number(write_scenario, stroke_scenario):
    wps = stroke_scenario["path"]["waypoints"]
    wps.insert(1, dict(wps[0]))
    with pytest.warns(UserWarning, match="waypoint 1 repeats waypoint 0"):
        sc = load_scenario(write_scenario(stroke_scenario))
    assert len(sc.path.positions) == 2
    assert list(sc.path.waypoint_indices) == [0, 2]


@pytest.mark.parametrize("method", ["lookahead-paper", "linear", "toppra"])
def test_method_field(write_scenario, stroke_scenario, method):
    stroke_scenario["method"] = method
    sc = load_scenario(write_scenario(stroke_scenario))
    assert sc.method == method
    # the method is stored once, by name; the settings keep the planner's default variant
    assert sc.settings.method is Method.LOOKAHEAD
    assert plan_scenario(sc).method == method


def test_tool_offset_on_the_flange(write_scenario, stroke_scenario):
    offset = np.array([0.0, 0.0, 0.25])
    stroke_scenario.update(tcp_frame="tool0", tool={"xyz": offset.tolist()})
    robot = load_scenario(write_scenario(stroke_scenario)).robot
    flange = robot.model.getFrameId("tool0")
    q = np.radians([10, 30, 5, -40, 60, -40])

    tcp = robot.fk(q)
    data = robot.new_data()
    pin.framesForwardKinematics(robot.model, data, q)
    flange_pose = data.oMf[flange]
    np.testing.assert_allclose(tcp.rotation, flange_pose.rotation, atol=1e-12)
    np.testing.assert_allclose(
        tcp.translation - flange_pose.translation, flange_pose.rotation @ offset, atol=1e-12
    )
    assert np.linalg.norm(tcp.translation - flange_pose.translation) == pytest.approx(0.25)


def test_tool_rpy_follows_the_urdf_convention(tmp_path, write_scenario, stroke_scenario):
    """``tool.rpy_deg`` composes like a URDF ``<origin rpy>``: pinocchio's parser is the judge."""
    xyz, rpy = [0.01, -0.02, 0.25], [0.3, -0.2, 0.5]
    extra = (
        '  <link name="test_tip"/>\n  <joint name="test_tool" type="fixed">\n'
        '    <parent link="tool0"/><child link="test_tip"/>\n'
        f'    <origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>\n'
        "  </joint>\n</robot>"
    )
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "p6.urdf").write_text(urdf_text("painter6").replace("</robot>", extra))
    stroke_scenario["robot"] = "robots/p6.urdf"  # relative to the scenario file
    in_urdf = dict(stroke_scenario, tcp_frame="test_tip")
    in_tool = dict(
        stroke_scenario,
        tcp_frame="tool0",
        tool={"xyz": xyz, "rpy_deg": np.degrees(rpy).tolist()},
    )
    a = load_scenario(write_scenario(in_urdf, "a.yaml")).robot
    b = load_scenario(write_scenario(in_tool, "b.yaml")).robot

    rng = np.random.default_rng(0)
    for q in rng.uniform(-1.0, 1.0, size=(5, 6)):
        np.testing.assert_allclose(a.fk(q).homogeneous, b.fk(q).homogeneous, atol=1e-12)


def test_urdf_path_is_relative_to_the_scenario(tmp_path, monkeypatch, stroke_scenario):
    (tmp_path / "cell").mkdir()
    (tmp_path / "cell" / "p6.urdf").write_text(urdf_text("painter6"))
    scenario = tmp_path / "cell" / "job.yaml"
    scenario.write_text(yaml.safe_dump(dict(stroke_scenario, robot="p6.urdf", tcp_frame="gun_tip")))
    monkeypatch.chdir(tmp_path)

    sc = load_scenario("cell/job.yaml")
    assert sc.robot.name == "p6" and sc.name == "job"


# ---------------------------------------------------------------------- planning
def test_unknown_method_when_planning(write_scenario, stroke_scenario):
    sc = load_scenario(write_scenario(stroke_scenario))
    with pytest.raises(ScenarioError) as info:
        plan_scenario(sc, method="fastest")
    assert info.value.field == "method" and info.value.value == "fastest"


def test_method_argument_overrides_the_scenario(stroke_plan, write_scenario, stroke_scenario):
    sc = load_scenario(write_scenario(stroke_scenario))
    plan = plan_scenario(sc, method="linear")
    assert plan.method == "linear"
    assert stroke_plan.method == "lookahead"


# ---------------------------------------------------------------------- issue 12.2
def test_tiny_path_with_default_timing_plans_like_the_library(write_scenario, stroke_scenario):
    """A 2 mm dab: the defaults are not the file's, so nothing is blamed on them."""
    del stroke_scenario["sample_time"], stroke_scenario["output_dt"]
    stroke_scenario["path"]["waypoints"][1]["xyz"] = [2.0, 0.002, 1.1]
    sc = load_scenario(write_scenario(stroke_scenario))
    assert sc.path.length == pytest.approx(0.002)
    assert sc.settings.sample_time == 0.004  # longer than the path: the planner shortens it
    plan = plan_scenario(sc)
    assert plan.check.ok() and plan.trajectory.length == pytest.approx(0.002, abs=1e-9)


def test_check_timing_blames_only_fields_the_file_sets():
    rd = Reader(None)
    # too long a step, too long a period for a 2 mm path at 1 m/s: fine as defaults
    check_timing(rd, 0.002, 1.0, 0.004, 0.004, sample_time_set=False, output_dt_set=False)
    with pytest.raises(ScenarioError) as info:
        check_timing(rd, 0.002, 1.0, 0.004, 0.004, sample_time_set=True, output_dt_set=False)
    assert info.value.field == "sample_time"
    with pytest.raises(ScenarioError) as info:
        check_timing(rd, 0.002, 1.0, 0.0005, 0.004, sample_time_set=False, output_dt_set=True)
    assert info.value.field == "output_dt"
    # far too many samples at the defaults: the path is the culprit, sample_time the remedy
    with pytest.raises(ScenarioError) as info:
        check_timing(rd, 9.16, 0.001, 0.004, 0.004, sample_time_set=False, path_value="p")
    assert info.value.field == "path" and info.value.value == "p"
    assert "set a longer sample_time" in str(info.value)


def test_waypoint_beyond_reach_names_its_field_and_line(write_scenario, stroke_scenario):
    stroke_scenario["path"]["waypoints"][1]["xyz"] = [2000.0, 400.0, 1100.0]
    path = write_scenario(stroke_scenario)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert err.field == "path.waypoints[1].xyz" and err.value == [2000.0, 400.0, 1100.0]
    lines = [i for i, t in enumerate(path.read_text().splitlines(), 1) if "xyz:" in t]
    line = lines[1]  # waypoint 1's xyz key
    assert f"(line {line})" in str(err) and "did you mean metres?" in str(err)


def test_merge_keys_and_anchors_in_a_scenario(write_scenario):
    text = (
        "robot: painter6\nseed_q_deg: [0, 30, 0, -40, 60, -40]\n"
        "limits: &lim {speed: 1.0, joint_acceleration_deg: 540}\n"
        "path:\n  waypoints:\n"
        "    - &gun {xyz: [2.0, 0.0, 1.1], rpy_deg: [0, 90, 0]}\n"
        "    - {<<: *gun, xyz: [2.0, 0.2, 1.1]}\n"
        "    - <<: *gun\n      xyz: [2.0, 0.4, 1.1]\n"
    )
    sc = load_scenario(write_scenario(text))
    np.testing.assert_array_equal(sc.path.positions[:, 1], [0.0, 0.2, 0.4])
    assert sc.limits.speed == 1.0


# ------------------------------------------------------------- where a URDF is read from
def _urdf_scenario(stroke_scenario: dict, robot: str) -> str:
    return yaml.safe_dump({**stroke_scenario, "robot": robot, "tcp_frame": "gun_tip"})


def test_scenario_from_a_stream_reads_its_urdf_from_the_current_directory(
    tmp_path, monkeypatch, stroke_scenario
):
    """``sprayplan plan /dev/stdin``: a relative URDF is beside the user, not in /proc/<pid>/fd."""
    (tmp_path / "arm.urdf").write_text(urdf_text("painter6"))
    monkeypatch.chdir(tmp_path)
    read, write = os.pipe()
    with os.fdopen(write, "w") as stream:
        stream.write(_urdf_scenario(stroke_scenario, "arm.urdf"))
    try:
        scenario = load_scenario(f"/dev/fd/{read}")
    finally:
        os.close(read)
    assert scenario.robot.name == "arm" and scenario.robot.model.existFrame("gun_tip")


def test_robot_path_that_is_a_directory_says_so(tmp_path, stroke_scenario):
    (tmp_path / "arm.urdf").mkdir()
    path = tmp_path / "scenario.yaml"
    path.write_text(_urdf_scenario(stroke_scenario, "arm.urdf"))
    with pytest.raises(RobotError, match="is a directory") as info:
        load_scenario(path)
    assert str(tmp_path / "arm.urdf") in str(info.value) and "not found" not in str(info.value)
