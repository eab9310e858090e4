"""Batches and sweeps: executors (serial, local pool, Dask), failures, lost workers, Ctrl-C."""

from __future__ import annotations

import copy
import io
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import PAPER, STROKE

from sprayplan import batch
from sprayplan.batch import (
    SUMMARY_FILE,
    PoolExecutor,
    SerialExecutor,
    Status,
    batch_tasks,
    parse_set,
    run_batch,
    run_task,
)
from sprayplan.cli import main
from sprayplan.errors import ScenarioError, SprayPlanError
from sprayplan.export import read_csv

#: A panel job small enough to paint, film included, in a fraction of a second.
SMALL_JOB = {
    "robot": "painter6",
    "seed_q_deg": [0, 30, 0, -40, 60, -40],
    "home_q_deg": [0, 0, 10, -40, 60, -40],
    "part": {
        "panel": {
            "center": [2.0, 0.2, 1.35],
            "normal": [-1, 0, 0],
            "up": [0, 0, 1],
            "width": 0.6,
            "height": 0.3,
        }
    },
    "brush": {"fan_width": 0.25, "standoff": 0.2, "overlap": 0.5, "target_thickness_um": 30},
    "raster": {"direction": "horizontal", "overspray": 0.1},
    "limits": {"speed": 0.8, "joint_acceleration_deg": 540},
}


def _default_sigint() -> None:
    """In the child, before it runs: SIGINT back to its default (pytest-xdist's workers ignore
    it, and an ignored SIGINT is inherited: Python then installs no KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def write_yaml(path: Path, data: dict) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


def stroke(speed: float) -> dict:
    data = copy.deepcopy(STROKE)
    data["limits"]["speed"] = speed
    return data


@pytest.fixture
def inputs(tmp_path) -> list[str]:
    """Three scenarios, one paint job and one file that is not YAML, in that order."""
    d = tmp_path / "in"
    files = [write_yaml(d / f"stroke_{i}.yaml", stroke(s)) for i, s in enumerate((0.6, 0.8, 1.0))]
    files.insert(2, write_yaml(d / "panel.yaml", SMALL_JOB))
    bad = d / "broken.yaml"
    bad.write_text("robot: [painter6\n")
    files.append(str(bad))
    return files


def folder_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def temp_files(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


@pytest.fixture(scope="module")
def cluster():
    """An in-process Dask LocalCluster: 2 worker processes of 1 thread, a task retried once
    after its worker is lost (``allowed-failures``: 1)."""
    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        with distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as c:
            yield c


# ---------------------------------------------------------------------------- sweeps
def test_parse_set_ranges_and_lists():
    ov = parse_set("limits.speed=0.6:1.2:7")
    assert ov.path == ("limits", "speed") and ov.label == "speed"
    assert ov.values == (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2)  # rounded: no 0.7999999999999999
    assert parse_set("approach.clearance=1:5:3").values == (1, 3, 5)  # whole numbers stay
    assert parse_set("brush.overlap=0.4, 0.5,0.6").values == (0.4, 0.5, 0.6)
    assert parse_set("raster.direction=horizontal,vertical").values == ("horizontal", "vertical")
    assert parse_set("path.waypoints[1].xyz=1").path == ("path", "waypoints", 1, "xyz")


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("limits.speed", "expected KEY=VALUES"),
        ("limits..speed=1", "not a field name"),
        ("limits.speed=", "no values"),
        ("limits.speed=0.6:1.2", "FROM:TO:COUNT"),
        ("limits.speed=a:1:3", "must be numbers"),
        ("limits.speed=0.6:1.2:1", ">= 2"),
        ("limits.speed=0.6:1.2:2.5", ">= 2"),
        ("limits.speed=0.5,,0.6", "empty"),
        ("limits.speed=0.5,0.5", "given twice"),
    ],
)
def test_parse_set_errors_name_the_key(text, reason):
    with pytest.raises(ScenarioError) as info:
        parse_set(text)
    message = str(info.value)
    assert message.startswith(f"--set {text.partition('=')[0]}") and reason in message


def test_sweep_writes_variants_table_and_plot(tmp_path, capsys):
    source = write_yaml(tmp_path / "stroke.yaml", STROKE)
    out = tmp_path / "sweep"
    argv = [
        "sweep",
        source,
        "--set",
        "limits.speed=0.5:1.0:2",
        "--set",
        "limits.joint_acceleration_deg=400,540",
        "--out-dir",
        str(out),
        "--workers",
        "1",
    ]
    assert main([*argv, "--quiet"]) == 0
    names = [
        f"stroke__speed={v}__joint_acceleration_deg={a}" for v in (0.5, 1.0) for a in (400, 540)
    ]
    assert sorted(p.name for p in (out / "variants").iterdir()) == sorted(
        f"{n}.yaml" for n in names
    )
    variant = yaml.safe_load((out / "variants" / f"{names[1]}.yaml").read_text())
    assert variant["limits"] == {"speed": 0.5, "joint_acceleration_deg": 540}
    rows = (out / SUMMARY_FILE).read_text().splitlines()
    header = rows[0].split(",")
    assert header[:4] == ["input", "name", "limits.speed", "limits.joint_acceleration_deg"]
    assert [r.split(",")[1] for r in rows[1:]] == names  # input order, first key slowest
    cycle = [float(r.split(",")[header.index("cycle_time_s")]) for r in rows[1:]]
    assert cycle[0] > cycle[2]  # slower gun, longer cycle
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert names[0] in printed and "4 of 4 written" in printed


def test_sweep_bad_value_is_a_user_error_and_writes_nothing(tmp_path, capsys):
    source = write_yaml(tmp_path / "stroke.yaml", STROKE)
    out = tmp_path / "sweep"
    code = main(["sweep", source, "--set", "limits.speed=0.5,-1", "--out-dir", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "--set limits.speed" in err and "> 0" in err and "limits.speed=-1" in err
    assert not out.exists()
    code = main(["sweep", source, "--set", "limits.sped=1", "--out-dir", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "--set limits.sped: unknown field in limits" in err


def test_variant_paths_stay_relative_to_the_original(tmp_path):
    data = {"robot": "robots/arm.urdf", "part": {"mesh": "door.stl"}}
    batch.sweeps._absolute_paths(data, tmp_path)
    assert data == {
        "robot": str(tmp_path / "robots/arm.urdf"),
        "part": {"mesh": str(tmp_path / "door.stl")},
    }
    named = {"robot": "painter6"}
    batch.sweeps._absolute_paths(named, tmp_path)
    assert named == {"robot": "painter6"}


# ---------------------------------------------------------------------------- batches
def test_names_are_safe_and_unique():
    assert batch.tasks._unique_names(["panel", "Panel", "panel", "summary", "a b/c", ".x"]) == [
        "panel",
        "Panel-2",
        "panel-3",
        "summary-2",
        "a_b_c",
        "_x",
    ]


def test_same_bytes_serially_on_the_pool_and_on_dask(inputs, tmp_path, cluster, capsys):
    """One broken file: exit 1, its message in the summary, every other output written;
    the outputs and the summary are the same bytes however they were run."""
    runs = {
        "serial": ["--workers", "1"],
        "pool": ["--workers", "2"],
        "dask": ["--scheduler", cluster.scheduler_address],
    }
    got = {}
    for name, how in runs.items():
        out = tmp_path / name
        assert main(["batch", *inputs, "--out-dir", str(out), "--quiet", *how]) == 1
        got[name] = folder_bytes(out)
        printed = capsys.readouterr().out
        assert "failed: broken" in printed and "not valid YAML" in printed
    assert got["pool"] == got["serial"] and got["dask"] == got["serial"]
    files = got["serial"]
    assert sorted(files) == sorted(
        ["stroke_0.csv", "stroke_1.csv", "panel.csv", "stroke_2.csv", SUMMARY_FILE]
    )
    rows = files[SUMMARY_FILE].decode().splitlines()
    cols = rows[0].split(",")
    table = [dict(zip(cols, r.split(",", len(cols) - 1), strict=True)) for r in rows[1:]]
    assert [r["name"] for r in table] == ["stroke_0", "stroke_1", "panel", "stroke_2", "broken"]
    assert [r["status"] for r in table] == ["ok"] * 4 + ["failed"]
    assert table[2]["kind"] == "job" and float(table[2]["film_cv"]) > 0
    assert table[0]["kind"] == "scenario" and table[0]["film_cv"] == ""
    assert "not valid YAML" in table[4]["error"]
    panel = read_csv(tmp_path / "serial" / "panel.csv")
    assert set(panel.extra) == {"gun", "stroke"}


def test_progress_plain_lines_when_not_a_terminal(inputs, tmp_path, capsys):
    assert main(["batch", *inputs[:2], "--out-dir", str(tmp_path / "o"), "--workers", "1"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == ["sprayplan: batch 1/2 stroke_0 ok", "sprayplan: batch 2/2 stroke_1 ok"]


def test_progress_bar_on_a_terminal():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    progress = batch.BatchProgress(2, stream=stream)
    record = batch.Record(0, "a", None, Status.FAILED, error="bad")
    progress(record)
    progress.close()
    assert progress.tty and progress.done == 1 and progress.failed == 1


def test_a_file_given_twice_is_planned_once(inputs, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["batch", inputs[0], inputs[0], "--out-dir", str(out), "--quiet"]) == 0
    assert "planned once" in capsys.readouterr().err
    assert len((out / SUMMARY_FILE).read_text().splitlines()) == 2


def test_dask_missing_is_a_one_line_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    with pytest.raises(SprayPlanError, match=r"install sprayplan\[dask\]"):
        batch.DaskExecutor("tcp://127.0.0.1:8786")


# ------------------------------------------------------------------------ lost workers
def _log_run(task) -> None:
    with open(Path(task.out_dir).parent / "runs.log", "a") as f:
        f.write(f"{task.name}\n")


def kill_once(task):
    """Runner: the task named victim kills its worker process the first time it runs."""
    _log_run(task)
    marker = Path(task.out_dir).parent / f"killed-{task.name}"
    if task.name == "victim" and not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return run_task(task)


def kill_always(task):
    """Runner: the task named victim kills its worker process every time; buggy raises."""
    _log_run(task)
    if task.name == "victim":
        os.kill(os.getpid(), signal.SIGKILL)
    if task.name == "buggy":
        raise RuntimeError("a bug in the runner")
    return run_task(task)


def stroke_batch(tmp_path: Path, n: int = 5, special=("victim",)) -> list:
    files = [write_yaml(tmp_path / "in" / f"s{i}.yaml", stroke(0.5 + 0.1 * i)) for i in range(n)]
    for name in special:
        files.insert(1, write_yaml(tmp_path / "in" / f"{name}.yaml", stroke(0.9)))
    return batch_tasks(files, tmp_path / "out")


def check_written_once(tmp_path: Path, result) -> None:
    out = tmp_path / "out"
    assert [r.index for r in result.records] == list(range(len(result.tasks)))
    written = sorted(p.name for p in out.iterdir())
    expected = sorted([SUMMARY_FILE] + [r.outputs[0] for r in result.records if not r.failed])
    assert written == expected and not temp_files(out)
    assert len((out / SUMMARY_FILE).read_text().splitlines()) == len(result.tasks) + 1


@pytest.fixture(scope="module")
def preloaded():
    """A forkserver with sprayplan and this module imported: its workers start in 0.1 s
    where spawned ones import for 2-3 s, and each test below starts its pool again after a
    lost worker (7.1 + 7.5 s -> 2.7 + 1.0 s). Losing a worker is the same either way; the
    spawn default is tested by the CLI's batches."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["sprayplan.batch", "sprayplan.cli", __name__])
    return ctx


def test_pool_worker_killed_mid_batch_is_retried_once(tmp_path, preloaded):
    tasks = stroke_batch(tmp_path)
    with PoolExecutor(2, context=preloaded) as pool:
        result = run_batch(tasks, pool, runner=kill_once)
        assert pool.restarts == 1
    assert not result.failed
    check_written_once(tmp_path, result)
    runs = (tmp_path / "runs.log").read_text().split()
    assert runs.count("victim") == 2
    assert all(1 <= runs.count(t.name) <= 2 for t in tasks)  # at most the neighbour re-ran
    serial = tmp_path / "serial"
    run_batch(batch_tasks([t.source for t in tasks], serial), SerialExecutor())
    assert folder_bytes(serial) == folder_bytes(tmp_path / "out")


def test_pool_worker_killed_twice_is_reported(tmp_path, preloaded):
    tasks = stroke_batch(tmp_path, n=3, special=("victim", "buggy"))
    with PoolExecutor(2, context=preloaded) as pool:
        result = run_batch(tasks, pool, runner=kill_always)
    assert [r.name for r in result.failed] == ["buggy", "victim"]
    assert "worker error (RuntimeError): a bug in the runner" in result.failed[0].error
    assert "worker process lost twice" in result.failed[1].error
    runs = (tmp_path / "runs.log").read_text().split()
    assert runs.count("victim") == 2  # once with a neighbour, once alone
    check_written_once(tmp_path, result)


def test_dask_worker_killed_mid_batch_is_retried(tmp_path, cluster):
    distributed = pytest.importorskip("distributed")
    tasks = stroke_batch(tmp_path, n=3)
    with distributed.Client(cluster) as client:
        result = run_batch(tasks, batch.DaskExecutor(client=client), runner=kill_once)
    assert not result.failed, result.failed
    check_written_once(tmp_path, result)
    assert (tmp_path / "runs.log").read_text().split().count("victim") == 2
    serial = tmp_path / "serial"
    run_batch(batch_tasks([t.source for t in tasks], serial), SerialExecutor())
    assert folder_bytes(serial) == folder_bytes(tmp_path / "out")


# ------------------------------------------------------------------------------ Ctrl-C
def test_ctrl_c_stops_the_pool_and_keeps_finished_results(tmp_path):
    """Four quick scenarios, then four that plan for seconds: Ctrl-C once the quick ones are
    written exits 130, keeps them whole, and leaves no temporary file and no summary."""
    fast = [write_yaml(tmp_path / "in" / f"fast{i}.yaml", STROKE) for i in range(4)]
    slow_data = yaml.safe_load(PAPER.read_text())
    # 460 000 path samples: seconds of planning even with the compiled kernels warm
    slow_data["sample_time"] = 0.00002
    slow = [write_yaml(tmp_path / "in" / f"slow{i}.yaml", slow_data) for i in range(4)]
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sprayplan.cli",
            "batch",
            *fast,
            *slow,
            "--out-dir",
            str(out),
            "--workers",
            "2",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,  # a pytest-xdist worker ignores SIGINT; its children would
    )
    try:
        wanted = {f"fast{i}.csv" for i in range(4)}
        deadline = time.monotonic() + 60
        while not wanted <= {p.name for p in out.glob("*.csv")}:
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.02)
        time.sleep(0.1)  # the slow ones are planning now
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr
    assert "interrupted; 4 of 8 results written" in stderr and "Traceback" not in stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(wanted)  # no summary, no .tmp
    reference = tmp_path / "reference"
    run_batch(batch_tasks(fast[:1], reference), SerialExecutor())
    for name in wanted:
        assert (out / name).read_bytes() == (reference / "fast0.csv").read_bytes()
