"""run_compare on the paper's experiment: every method on the same joint path, and the report."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from sprayplan import compare
from sprayplan.errors import PlanningError
from sprayplan.limits import Limits
from sprayplan.path import CartesianPath
from sprayplan.planner import PlannerSettings
from sprayplan.robot import Robot

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_experiment.yaml"


def _paper_scenario() -> SimpleNamespace:
    doc = yaml.safe_load(SCENARIO.read_text())
    robot = Robot.builtin(doc["robot"])
    wps = doc["path"]["waypoints"]
    P = np.array([w["xyz"] for w in wps])
    rots = Rotation.from_euler("xyz", [w["rpy_deg"] for w in wps], degrees=True)
    return SimpleNamespace(
        name="paper_experiment",
        source=str(SCENARIO),
        robot=robot,
        path=CartesianPath(P, rots),
        limits=Limits.for_robot(
            robot, doc["limits"]["speed"], np.radians(doc["limits"]["joint_acceleration_deg"])
        ),
        settings=PlannerSettings(),
        seed_q=np.radians(doc["seed_q_deg"]),
        method="lookahead",
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    calls: list[tuple[str, float]] = []
    result = compare.run_compare(_paper_scenario(), out, lambda m, f: calls.append((m, f)))
    return result, out, calls


def test_report_written_with_every_png_it_references(run):
    result, out, _ = run
    assert result.report_path == out / "report.html"
    text = result.report_path.read_text(encoding="utf-8")
    sources = re.findall(r'src="([^"]+)"', text)
    assert {"speed.png", "torques.png", "stages.png", "path.png", "profile.png"} <= set(sources)
    for src in sources:
        assert (out / src).is_file(), src
    assert (out / "profile.png").is_file()


def test_table_has_one_row_per_method(run):
    result, _, _ = run
    lines = result.table().splitlines()
    assert lines[0].startswith("method")
    rows = [ln for ln in lines[2:] if ln.split() and ln.split()[0] in compare.METHODS]
    assert [ln.split()[0] for ln in rows] == list(compare.METHODS)
    assert all("failed" not in ln for ln in rows)


def test_all_methods_share_the_joint_path(run):
    result, _, _ = run
    assert result.methods == compare.METHODS
    for r in result.results:
        assert r.ok, r.error
        assert r.plan.joint_path is result.joint_path


def test_the_figures_tell_the_paper_story(run):
    result, _, _ = run
    look, top, lin = result["lookahead"], result["toppra"], result["linear"]
    # TOPP-RA is the lower bound and the look-ahead is close to it
    assert top.duration_ratio == 1.0
    assert 1.0 <= look.duration_ratio <= 1.05
    # the look-ahead keeps every limit on its dense output; the linear move does not
    assert look.speed_ratio <= 1.0 + 1e-6
    assert look.worst_acceleration <= 1.0 + 1e-9
    assert lin.worst_acceleration > 1.5
    # at equal cycle time the linear move runs faster than the desired speed
    eq = result["linear-equal-time"]
    assert eq.duration == pytest.approx(look.duration, rel=0.01)
    assert eq.speed_ratio > 1.0
    # filtering bounds the look-ahead's jerk below TOPP-RA's
    assert look.max_jerk < top.max_jerk
    # the look-ahead slows down only near the turns
    assert 0.8 < look.fraction_at_speed < 1.0


def test_torques_of_joints_1_to_3(run):
    result, _, _ = run
    for r in result.results:
        assert r.torque_rms.shape == (3,) and np.all(r.torque_rms > 0)
        assert np.all(r.torque_peak >= r.torque_rms)
    assert "estimate" in result.torque_note


def test_progress_is_monotonic_and_ends_at_one(run):
    _, _, calls = run
    fractions = [f for _, f in calls]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert all(b >= a for a, b in zip(fractions[:-1], fractions[1:], strict=True))
    messages = " ".join(m for m, _ in calls)
    for word in ("inverse kinematics", "toppra", "report"):
        assert word in messages


def test_to_dict_is_json(run):
    result, _, _ = run
    doc = json.loads(json.dumps(result.to_dict()))
    assert [m["method"] for m in doc["methods"]] == list(compare.METHODS)
    assert doc["samples"] == len(result.joint_path.s)


def test_a_failing_method_is_reported_not_raised(monkeypatch):
    robot = Robot.builtin("painter6")
    P = np.array([[2.0, -0.3, 1.2], [2.0, 0.3, 1.2]])
    scenario = SimpleNamespace(
        name="stroke",
        robot=robot,
        path=CartesianPath(P, Rotation.from_euler("xyz", [[0, 90, 0]] * 2, degrees=True)),
        limits=Limits.for_robot(robot, 0.5, np.radians(540)),
        settings=None,
        seed_q=np.radians([0, 30, 0, -40, 60, -40]),
    )

    def broken(*args, **kwargs):
        raise PlanningError("TOPP-RA found no parameterization")

    monkeypatch.setattr(compare, "plan_toppra", broken)
    result = compare.run_compare(scenario, None)
    assert result.report_path is None
    assert not result["toppra"].ok
    assert "no parameterization" in result["toppra"].error
    assert np.isnan(result["lookahead"].duration_ratio)
    assert "toppra failed" in result.table()


def test_scenario_file_goes_through_io():
    pytest.importorskip("sprayplan.io")
    result = compare.run_compare(str(SCENARIO), None)
    assert result.methods == compare.METHODS
