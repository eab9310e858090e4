"""Exports: the CSV and the atomic writes every output goes through."""

from __future__ import annotations

import dataclasses
import os
import stat
import threading

import numpy as np
import pytest
import yaml

from sprayplan.errors import OutputError
from sprayplan.export import check_output_path, csv_header, read_csv, write_csv, write_output
from sprayplan.scenario import load_scenario, plan_scenario


@pytest.fixture(scope="module")
def stroke_plan(tmp_path_factory):
    """The small stroke scenario, planned once for the module."""
    from conftest import STROKE

    path = tmp_path_factory.mktemp("stroke") / "stroke.yaml"
    path.write_text(yaml.safe_dump(STROKE))
    return plan_scenario(load_scenario(path))


# ---------------------------------------------------------------------- CSV
def test_csv_round_trip_is_exact(stroke_plan, tmp_path):
    tr = stroke_plan.trajectory
    out = write_csv(tr, tmp_path / "traj.csv")

    header = out.read_text().splitlines()[0].split(",")
    names = tr.joint_names
    assert header[:6] == ["t", "s", "v", "x", "y", "z"]
    assert header[6:] == (
        [f"q_{j}" for j in names] + [f"qd_{j}" for j in names] + [f"qdd_{j}" for j in names]
    )
    assert header == csv_header(names)
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    n = len(names)
    assert table.shape == (len(tr.t), 6 + 3 * n)
    columns = np.hstack([tr.t[:, None], tr.s[:, None], tr.v[:, None], tr.position])
    np.testing.assert_array_equal(table[:, :6], columns)
    q, qd, qdd = table[:, 6 : 6 + n], table[:, 6 + n : 6 + 2 * n], table[:, 6 + 2 * n :]
    np.testing.assert_array_equal(q, tr.q)
    np.testing.assert_array_equal(qd, tr.qd)
    np.testing.assert_array_equal(qdd, tr.qdd)
    # what a controller recomputes from the file (central differences, written out here
    # independently of the planner's code) is what the planner checked
    dt = float(table[1, 0] - table[0, 0])
    np.testing.assert_allclose(qd[1:-1], (q[2:] - q[:-2]) / (2 * dt), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        qdd[1:-1], (q[2:] - 2 * q[1:-1] + q[:-2]) / dt**2, rtol=1e-6, atol=1e-6
    )


def test_csv_write_leaves_no_temporary_file(stroke_plan, tmp_path):
    out = tmp_path / "traj.csv"
    out.write_text("old\n")
    write_csv(stroke_plan.trajectory, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.csv"]
    assert out.read_text().startswith("t,s,v,")


def test_csv_file_mode_follows_the_umask(stroke_plan, tmp_path):
    old = os.umask(0o022)
    try:
        out = write_csv(stroke_plan.trajectory, tmp_path / "traj.csv")
    finally:
        os.umask(old)
    assert out.stat().st_mode & 0o777 == 0o644


@pytest.mark.parametrize("exc", [KeyboardInterrupt, OSError(28, "No space left on device")])
def test_interrupted_write_keeps_the_old_file(stroke_plan, tmp_path, monkeypatch, exc):
    out = tmp_path / "traj.csv"
    out.write_bytes(b"old\n")

    def fail(fd):
        raise exc

    monkeypatch.setattr(os, "fsync", fail)
    expected = KeyboardInterrupt if exc is KeyboardInterrupt else OutputError
    with pytest.raises(expected):
        write_csv(stroke_plan.trajectory, out)
    assert out.read_bytes() == b"old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["traj.csv"]


def test_check_output_path(tmp_path):
    assert check_output_path(tmp_path / "t.csv") == tmp_path / "t.csv"
    assert list(tmp_path.iterdir()) == []  # the probe file is gone
    with pytest.raises(OutputError, match="does not exist"):
        check_output_path(tmp_path / "missing" / "t.csv")
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="not a directory"):
        check_output_path(tmp_path / "file" / "t.csv")


def test_same_scenario_gives_identical_bytes(write_scenario, stroke_scenario, tmp_path):
    path = write_scenario(stroke_scenario)
    a = write_csv(plan_scenario(load_scenario(path)).trajectory, tmp_path / "a.csv")
    b = write_csv(plan_scenario(load_scenario(path)).trajectory, tmp_path / "b.csv")
    assert a.read_bytes() == b.read_bytes()


# ---------------------------------------------------------------------- summary
def test_summary_table(stroke_plan):
    text = stroke_plan.table()
    sm = stroke_plan.summary()
    assert f"{sm.duration:.3f}" in text and "duration [s]" in text
    assert f"{sm.length:.3f}" in text and "path length [m]" in text
    assert "time [ms]" in text
    for key, label in (("joint_acceleration", "joint acceleration"), ("speed", "TCP speed")):
        row = next(line for line in text.splitlines() if line.startswith(label))
        assert f"{sm.worst[key]:.4f}" in row
        assert ("yes" in row) == (sm.worst[key] <= 1 + 1e-6)
    row = next(line for line in text.splitlines() if line.startswith("joint acceleration"))
    assert row.endswith(sm.worst_joint["joint_acceleration"])


def test_summary_flags_a_violated_limit(stroke_plan):
    check = stroke_plan.check
    acc = np.array(check.joint_acceleration, dtype=float)
    acc[2] = 1.5
    bad = dataclasses.replace(stroke_plan, check=dataclasses.replace(check, joint_acceleration=acc))
    row = next(line for line in bad.table().splitlines() if line.startswith("joint acceleration"))
    assert "1.5000" in row and "NO" in row and row.endswith(stroke_plan.trajectory.joint_names[2])


def test_csv_read_back_gives_the_same_trajectory(stroke_plan, tmp_path):
    tr = stroke_plan.trajectory
    gun = (np.arange(len(tr.t)) % 3 == 0).astype(int)
    out = write_csv(tr, tmp_path / "traj.csv", extra={"gun": gun})
    table = read_csv(out)
    np.testing.assert_array_equal(table.trajectory.q, tr.q)
    np.testing.assert_array_equal(table.trajectory.qd, tr.qd)
    np.testing.assert_array_equal(table.trajectory.t, tr.t)
    assert table.trajectory.joint_names == tr.joint_names
    np.testing.assert_array_equal(table.extra["gun"], gun)
    assert table.columns[-1] == "gun"


# ---------------------------------------------------------------------- output nodes (12.3)
def test_check_output_path_refuses_an_input(tmp_path):
    """OutputError is an OSError: it used to be swallowed by the samefile guard."""
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text("robot: painter6\n")
    (tmp_path / "link.yaml").symlink_to("scenario.yaml")
    os.link(scenario, tmp_path / "hard.yaml")
    for name in ("scenario.yaml", "link.yaml", "hard.yaml"):
        with pytest.raises(OutputError, match="is the input file"):
            check_output_path(tmp_path / name, [scenario])
    assert scenario.read_text() == "robot: painter6\n"


def test_symlink_to_a_device_is_written_through(tmp_path):
    link = tmp_path / "null.csv"
    link.symlink_to("/dev/null")
    target = check_output_path(link)
    assert target == link  # not resolved: /dev/stderr -> /proc/self/fd/2 -> "pipe:[...]"
    write_output(target, lambda f: f.write(b"t,s,v\n"))
    assert link.is_symlink() and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_dangling_symlink_creates_its_target(tmp_path):
    (tmp_path / "link.csv").symlink_to("target.csv")
    target = check_output_path(tmp_path / "link.csv")
    assert target == (tmp_path / "target.csv").resolve()
    write_output(target, lambda f: f.write(b"new\n"))
    assert (tmp_path / "link.csv").read_bytes() == b"new\n"
    assert (tmp_path / "link.csv").is_symlink()


def test_the_file_stdout_goes_to_is_stdout(tmp_path, monkeypatch):
    """``--out /dev/stdout`` (or the file stdout is redirected to) means ``-``."""
    redirected = tmp_path / "log.txt"
    with open(redirected, "w") as stream:
        monkeypatch.setattr("sys.stdout", stream)
        assert str(check_output_path(redirected)) == "-"
        assert check_output_path(tmp_path / "other.csv") == tmp_path / "other.csv"


def test_fifo_is_written_through(tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    write_output(check_output_path(fifo), lambda f: f.write(b"t,s,v\n1,2,3\n"))
    reader.join(timeout=10)
    assert got == [b"t,s,v\n1,2,3\n"] and stat.S_ISFIFO(fifo.lstat().st_mode)


@pytest.mark.parametrize("bad", ["", "   ", "results/"])
def test_check_output_path_refuses_names_of_no_file(tmp_path, bad):
    text = bad if not bad.endswith("/") else f"{tmp_path}/{bad}"
    with pytest.raises(OutputError, match="empty|slash"):
        check_output_path(text)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- positions (12.4)
def test_summary_has_a_joint_position_row(stroke_plan):
    sm = stroke_plan.summary()
    assert 0 < sm.worst["joint_position"] < 1
    row = next(line for line in stroke_plan.table().splitlines() if line.startswith("joint pos"))
    assert f"{sm.worst['joint_position']:.4f}" in row and "yes" in row
    assert row.endswith(sm.worst_joint["joint_position"])


def test_violation_reports_a_position_beyond_the_range(stroke_plan):
    tr, lim = stroke_plan.trajectory, stroke_plan.limits
    j = 3
    upper = np.array(lim.joint_upper)
    upper[j] = tr.q[:, j].max() - 0.01  # 10 mrad short of where the output goes
    tight = dataclasses.replace(lim, joint_upper=upper)
    bad = dataclasses.replace(stroke_plan, limits=tight, check=tr.check(tight))

    err = bad.violation()

    assert err.limit_name == "joint_position" and err.joint == tr.joint_names[j]
    half = 0.5 * (upper[j] - lim.joint_lower[j])
    assert err.value / err.limit == pytest.approx(1 + 0.01 / half)
    assert f"joint {tr.joint_names[j]} is {tr.q[:, j].max():.9g}, 0.01 above its upper" in str(err)
    assert err.time == pytest.approx(tr.t[int(np.argmax(tr.q[:, j]))])
    row = next(line for line in bad.table().splitlines() if line.startswith("joint position"))
    assert "NO" in row
