"""The command line: commands, output, progress, warnings, Ctrl-C."""

from __future__ import annotations

import io
import json
import signal
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
import yaml
from conftest import PAPER

import sprayplan
import sprayplan.analysis.compare
import sprayplan.analysis.report
import sprayplan.cli
import sprayplan.kernels.compiled
from sprayplan.cli import _Progress, main
from sprayplan.export import csv_header
from sprayplan.scenario import Scenario


def _default_sigint() -> None:
    """In the child, before it runs: SIGINT back to its default (pytest-xdist's workers ignore
    it, and an ignored SIGINT is inherited: Python then installs no KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_robots_lists_the_builtins(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    line = next(line for line in out.splitlines() if line.startswith("painter6"))
    assert sprayplan.kinematics.robots.BUILTINS["painter6"].description in line


def test_robot_urdf_loads_in_pinocchio(capsys):
    assert main(["robot", "urdf", "painter6"]) == 0
    model = pin.buildModelFromXML(capsys.readouterr().out)
    assert model.nq == 6
    assert model.existFrame("gun_tip") and model.existFrame("tool0")


def test_robot_urdf_unknown_name(capsys):
    assert main(["robot", "urdf", "painter7"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "painter7" in err and "painter6" in err


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    first, kernels = capsys.readouterr().out.strip().splitlines()
    assert first == f"sprayplan {sprayplan.__version__}"
    ready, why = sprayplan.kernels.compiled.status()
    assert kernels == f"compiled kernels: {'yes' if ready else 'no'}, {why}"


@pytest.mark.parametrize("argv", [[], ["plan"], ["plan", "x.yaml", "--method", "fastest"]])
def test_usage_errors_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "usage:" in capsys.readouterr().err


def test_plan_writes_csv_and_prints_summary(write_scenario, stroke_scenario, tmp_path, capsys):
    out = tmp_path / "traj.csv"
    code = main(["plan", str(write_scenario(stroke_scenario)), "--out", str(out), "--quiet"])

    captured = capsys.readouterr()
    assert code == 0
    assert captured.err == ""
    assert "duration [s]" in captured.out and "joint acceleration" in captured.out
    assert str(out) in captured.out
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == csv_header([f"joint_{i}" for i in range(1, 7)])
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape[1] == 6 + 3 * 6
    assert table[0, 0] == 0.0 and np.all(np.diff(table[:, 0]) > 0)
    assert table[-1, 1] == pytest.approx(0.4, abs=1e-9)  # the whole stroke is covered


def test_plan_without_out_writes_nothing(write_scenario, stroke_scenario, tmp_path, capsys):
    scenario = write_scenario(stroke_scenario)
    assert main(["plan", str(scenario), "--quiet", "--method", "linear"]) == 0
    assert "linear" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == [scenario.name]


def test_progress_on_stderr_unless_quiet(write_scenario, stroke_scenario, capsys):
    scenario = str(write_scenario(stroke_scenario))
    assert main(["plan", scenario]) == 0
    err = capsys.readouterr().err.splitlines()
    assert any(line.startswith("sprayplan: ik") and line.endswith("%") for line in err)
    assert 2 <= len(err) <= 12  # a few lines, not one per sample
    assert main(["plan", scenario, "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_progress_bar_on_a_terminal():
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal()
    progress = _Progress(stream)
    for k in range(101):
        progress("ik", k / 100)
    progress("profile", 0.5)
    progress.close()
    out = stream.getvalue()
    # a live bar (rich), redrawn in place: the stage names and the final percentage show,
    # and it does not print a line per update
    assert "sprayplan: ik" in out and "sprayplan: profile" in out and "100 %" in out
    assert out.count("\n") < 20
    assert progress.dirty is False


def test_warnings_are_one_line_each(write_scenario, stroke_scenario, capsys):
    wps = stroke_scenario["path"]["waypoints"]
    wps.insert(1, dict(wps[0]))  # repeated: dropped
    wps[2] = {"xyz": wps[2]["xyz"], "quat_wxyz": [0.0, 0.0, 1.5, 0.0]}  # not unit: normalised
    code = main(["plan", str(write_scenario(stroke_scenario)), "--quiet"])

    err = capsys.readouterr().err.splitlines()
    assert code == 0
    assert len(err) == 2
    assert all(line.startswith("sprayplan: warning: ") for line in err)
    assert any("waypoint 1 repeats waypoint 0" in line for line in err)
    assert any("path.waypoints[2].quat_wxyz" in line for line in err)


def test_compare_delegates(write_scenario, stroke_scenario, tmp_path, monkeypatch, capsys):
    calls = []

    class Result:
        def table(self) -> str:
            return "the comparison table"

    def run_compare(scenario, progress):
        calls.append(("run", scenario, progress))
        return Result()

    def write_report(result, folder):
        calls.append(("write", result, folder))

    monkeypatch.setattr(sprayplan.analysis.compare, "run_compare", run_compare)
    monkeypatch.setattr(sprayplan.analysis.report, "write_report", write_report)
    report = tmp_path / "report"
    code = main(["compare", str(write_scenario(stroke_scenario)), "--report", str(report)])

    assert code == 0
    assert capsys.readouterr().out.strip() == "the comparison table"
    (_, scenario, progress), (_, result, folder) = calls
    assert isinstance(scenario, Scenario) and str(folder) == str(report)
    assert callable(progress) and isinstance(result, Result)


def test_compare_report_path_is_a_file(write_scenario, stroke_scenario, tmp_path, capsys):
    (tmp_path / "report").write_text("not a directory")
    scenario = str(write_scenario(stroke_scenario))
    code = main(["compare", scenario, "--report", str(tmp_path / "report"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "report" in err and "is a file" in err
    assert (tmp_path / "report").read_text() == "not a directory"


def test_toppra_unavailable_is_a_clean_error(write_scenario, stroke_scenario, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "toppra", None)  # import raises ImportError
    code = main(["plan", str(write_scenario(stroke_scenario)), "--method", "toppra", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("sprayplan: error: method toppra") and err.count("\n") == 1


def test_keyboard_interrupt_in_process(
    write_scenario, stroke_scenario, tmp_path, monkeypatch, capsys
):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sprayplan.cli, "plan_scenario", interrupted)
    out = tmp_path / "traj.csv"
    code = main(["plan", str(write_scenario(stroke_scenario)), "--out", str(out), "--quiet"])
    assert code == 130
    assert "interrupted" in capsys.readouterr().err
    assert not out.exists()


def test_sigint_while_planning(tmp_path):
    """Ctrl-C during the IK of a long run: exit code 130, no output file, no temporary file."""
    data = yaml.safe_load(PAPER.read_text())
    # 460 000 path samples: seconds of planning even with the compiled kernels (a warm cache
    # plans the paper's 2 292 in 27 ms), so the signal always arrives while it plans
    data["sample_time"] = 0.00002
    scenario = tmp_path / "long.yaml"
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / "traj.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sprayplan.cli", "plan", str(scenario), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,  # a pytest-xdist worker ignores SIGINT; its children would
    )
    try:
        first = proc.stderr.readline()  # the first progress line: IK has started
        assert first.startswith("sprayplan: ik"), first
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.yaml"]


def test_plan_json_is_the_same_bytes_every_run(write_scenario, stroke_scenario, tmp_path):
    """No wall time in --json unless --timings: two runs of one input write the same bytes."""
    scenario = str(write_scenario(stroke_scenario))
    first, second, timed = (tmp_path / f"{n}.json" for n in ("a", "b", "t"))
    for js in (first, second):
        assert main(["plan", scenario, "--json", str(js), "--quiet"]) == 0
    assert first.read_bytes() == second.read_bytes()
    assert b"timings_s" not in first.read_bytes()
    assert main(["plan", scenario, "--json", str(timed), "--timings", "--quiet"]) == 0
    doc = json.loads(timed.read_text())
    assert set(doc) == set(json.loads(first.read_text())) | {"timings_s"}
    assert doc["timings_s"] and all(v >= 0 for v in doc["timings_s"].values())


def test_paint_json_is_the_same_bytes_every_run(tmp_path):
    job = str(PAPER.parent.parent / "jobs" / "panel.yaml")
    first, second, timed = (tmp_path / f"{n}.json" for n in ("a", "b", "t"))
    for js in (first, second):
        assert main(["paint", job, "--no-film", "--json", str(js), "--quiet"]) == 0
    assert first.read_bytes() == second.read_bytes()
    doc = json.loads(first.read_text())
    assert "timings_s" not in doc and "planning_time_s" not in doc
    assert main(["paint", job, "--no-film", "--json", str(timed), "--timings", "--quiet"]) == 0
    timings = json.loads(timed.read_text())["timings_s"]
    assert "program path" in timings and all(v >= 0 for v in timings.values())
