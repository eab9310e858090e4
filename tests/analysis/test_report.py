"""The report: PNG figures and an offline HTML page, with the Agg backend."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sprayplan.analysis import report
from sprayplan.analysis.compare import MethodResult, run_compare
from sprayplan.errors import OutputError
from sprayplan.kinematics.path import CartesianPath
from sprayplan.kinematics.robot import Robot
from sprayplan.planning.limits import Limits
from sprayplan.planning.results import PlannerSettings
from sprayplan.scenario import Scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def comparison():
    """Every method on a short U-turn (2.4 m) in the plane x = 2 m; nothing written yet."""
    matplotlib.use("Agg")
    robot = Robot.builtin("painter6")
    P = np.array([(2, -0.4, 1.3), (2, 0.3, 1.3), (2, 0.45, 1.2), (2, 0.3, 1.1), (2, -0.4, 1.1)])
    path = CartesianPath(P, Rotation.from_euler("xyz", [[0, 90, 0]] * len(P), degrees=True))
    scenario = Scenario(
        name="u-turn",
        source=Path("u-turn.yaml"),
        robot=robot,
        path=path,
        limits=Limits.for_robot(robot, 1.0, np.radians(540)),
        settings=PlannerSettings(),
        seed_q=np.radians([0, 30, 0, -40, 60, -40]),
    )
    return run_compare(scenario)


@pytest.fixture(scope="module")
def written(comparison, tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "nested" / "dir"
    page, figures = report.write_report(comparison, out)
    return out, page, figures


def test_agg_backend_in_use(written):
    assert matplotlib.get_backend().lower() == "agg"


def test_every_figure_is_a_png(written):
    out, _, figures = written
    assert sorted(p.name for p in figures) == sorted(report.FIGURES.values())
    for file in figures:
        assert file.parent == out
        data = file.read_bytes()
        assert data[:8] == PNG_MAGIC
        assert len(data) > 10_000  # something was drawn


def test_html_is_offline_and_its_images_exist(written):
    out, page, _ = written
    text = page.read_text(encoding="utf-8")
    sources = re.findall(r'<img src="([^"]+)"', text)
    assert len(sources) == len(report.FIGURES)
    for src in sources:
        assert "/" not in src and ":" not in src  # relative, beside the page
        assert (out / src).is_file()
    assert "<script" not in text.lower()
    assert "http://" not in text and "https://" not in text
    assert "estimates" in text  # the torque note
    assert text.count("<tr>") >= 1 + 5  # header and one row per method


def test_html_marks_broken_limits(comparison):
    text = report.render_html(comparison, dict(report.FIGURES))
    # the linear move breaks a joint acceleration limit, the look-ahead does not
    assert 'class="bad">' in text and 'class="good">' in text
    assert "linear move at the set speed" in text


def test_failed_method_is_shown_not_plotted(comparison, tmp_path, monkeypatch):
    failed = MethodResult("toppra", None, error="PlanningError: no parameterization")
    results = tuple(failed if r.name == "toppra" else r for r in comparison.results)
    sens = comparison.sensitivity  # as run_compare makes it: no sweep against a failure
    reductions = {k: v for k, v in sens.reductions.items() if k != "toppra"}
    broken = replace(comparison, results=results, sensitivity=replace(sens, reductions=reductions))
    drawn = []  # the figures as drawn, not rendered to PNG (the test below renders them)
    monkeypatch.setattr(report, "_save", lambda fig, file: drawn.append(fig) or Path(file))
    page, _ = report.write_report(broken, tmp_path)
    assert "failed: PlanningError: no parameterization" in page.read_text(encoding="utf-8")
    assert len(drawn) == len(report.FIGURES)
    labels = [ln.get_label() for fig in drawn for ax in fig.axes for ln in ax.get_lines()]
    others = [r.label for r in results if r.ok]
    assert all(any(o in lab for lab in labels) for o in others)  # the others are drawn
    assert not any(failed.label in lab for lab in labels), failed.label


def test_html_has_the_motor_side(comparison):
    text = report.render_html(comparison, dict(report.FIGURES))
    assert "<h2>Motor side</h2>" in text
    assert "reflected inertia I_m N&sup2;" in text
    assert "RMS motor &tau; J1" in text
    assert "motor_sensitivity.png" in text and "motor_torques.png" in text
    assert "controller stand-in" in text
    # one reduction row per other method, in percent
    table = text.split("RMS torque reduction against each method")[1]
    assert table.count(" %</td>") >= 5 * (6 + 3)


def test_without_a_motor_model_every_figure_is_still_written(comparison, tmp_path):
    bare = replace(
        comparison,
        motor=None,
        sensitivity=None,
        results=tuple(replace(r, motors=None) for r in comparison.results),
    )
    page, figures = report.write_report(bare, tmp_path)
    assert sorted(p.name for p in figures) == sorted(report.FIGURES.values())
    for file in figures:
        assert file.read_bytes()[:8] == PNG_MAGIC
    text = page.read_text(encoding="utf-8")
    assert "No motor model" in text
    assert "RMS torque reduction against each method" not in text


def test_sensitivity_plot_draws_one_line_per_other_method(comparison, tmp_path, monkeypatch):
    drawn = []
    monkeypatch.setattr(report, "_save", lambda fig, file: drawn.append(fig) or Path(file))
    report.plot_motor_sensitivity(comparison, tmp_path / "s.png")
    axes = drawn[0].axes
    assert len(axes) == 3
    others = len(comparison.results) - 1
    for ax in axes:
        curves = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
        assert len(curves) == others
        np.testing.assert_allclose(curves[0].get_xdata(), comparison.sensitivity.factors)


def test_plane_axes_name_the_base_axes():
    pts = np.column_stack([np.full(50, 2.0), np.linspace(-1, 1, 50), np.sin(np.linspace(0, 3, 50))])
    x, y, lx, ly = report._plane_axes(pts)
    assert (lx, ly) == ("y [m]", "z [m]")
    np.testing.assert_allclose(x, pts[:, 1])
    tilted = pts @ Rotation.from_euler("z", 30, degrees=True).as_matrix().T
    _, _, lx, _ = report._plane_axes(tilted)
    assert "in plane" in lx


def test_unwritable_directory_raises_output_error(comparison, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(OutputError):
        report.write_report(comparison, blocker / "report")
