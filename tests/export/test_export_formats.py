"""Export formats: ROS 2 JSON/YAML, the MCAP bag, NPZ, and the dispatcher by extension."""

from __future__ import annotations

import json
import os
import tempfile
import zipfile

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader

from sprayplan.errors import OutputError
from sprayplan.export import (
    FORMATS,
    GUN_TOPIC,
    TRAJECTORY_TOPIC,
    format_for,
    read_csv,
    trajectory_document,
    trajectory_message,
    write_bag,
    write_json,
    write_npz,
    write_trajectory,
    write_yaml,
)
from sprayplan.export.bag import typestore
from sprayplan.planning.trajectory import Trajectory
from sprayplan.scenario import load_scenario, plan_scenario

PAPER = os.path.join(
    os.path.dirname(__file__), os.pardir, os.pardir, "scenarios", "paper_experiment.yaml"
)
YamlLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # same resolver, C speed

#: gun events inside the paper trajectory (9.484 s); the last one at its very end
GUN = [(0.0, True), (2.5, False), (3.004, True), (9.484, False)]


@pytest.fixture(scope="module")
def paper():
    """The paper experiment's trajectory (2372 samples, 6 joints), planned once."""
    return plan_scenario(load_scenario(PAPER)).trajectory


@pytest.fixture(scope="module")
def stroke(tmp_path_factory):
    """The small stroke scenario's trajectory, planned once."""
    from conftest import STROKE

    path = tmp_path_factory.mktemp("stroke") / "stroke.yaml"
    path.write_text(yaml.safe_dump(STROKE))
    return plan_scenario(load_scenario(path)).trajectory


def read_yaml(path):
    with open(path) as f:
        return yaml.load(f, Loader=YamlLoader)


def read_json(path):
    with open(path) as f:
        return json.load(f)


def expected_ns(tr: Trajectory) -> list[int]:
    """round(t * 1e9) per sample, with Python's round, independently of the writer."""
    return [round(float(t) * 1e9) for t in tr.t]


def check_message(msg: dict, tr: Trajectory) -> None:
    """Every field of a JointTrajectory dict against the trajectory, floats exactly."""
    assert list(msg) == ["header", "joint_names", "points"]
    assert msg["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
    assert msg["joint_names"] == list(tr.joint_names)
    points = msg["points"]
    assert len(points) == len(tr.t)
    for point in points:
        assert list(point) == ["positions", "velocities", "accelerations", "time_from_start"]
    for key, values in (("positions", tr.q), ("velocities", tr.qd), ("accelerations", tr.qdd)):
        got = np.array([p[key] for p in points])
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, values)
    ns = [p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in points]
    assert ns == expected_ns(tr)
    assert all(0 <= p["time_from_start"]["nanosec"] < 10**9 for p in points)
    assert all(type(p["time_from_start"]["sec"]) is int for p in points)


# ---------------------------------------------------------------------- JSON and YAML
@pytest.mark.parametrize(("writer", "reader"), [(write_json, read_json), (write_yaml, read_yaml)])
def test_ros_message_round_trip_is_exact(paper, tmp_path, writer, reader):
    out = writer(paper, tmp_path / "traj.out")
    msg = reader(out)
    check_message(msg, paper)
    assert msg == trajectory_message(paper)


def test_time_from_start_is_exact_at_4_ms(paper):
    ns = expected_ns(paper)
    assert paper.dt == 0.004
    assert ns == [k * 4_000_000 for k in range(len(paper.t))]
    # and far beyond this trajectory: k dt rounds to k * 4 ms exactly for a million samples
    k = np.arange(1_000_000)
    assert np.array_equal(np.rint(k * 0.004 * 1e9).astype(np.int64), k * 4_000_000)


@pytest.mark.parametrize(("writer", "reader"), [(write_json, read_json), (write_yaml, read_yaml)])
def test_gun_events_go_beside_the_message(paper, tmp_path, writer, reader):
    doc = reader(writer(paper, tmp_path / "prog.out", gun_events=GUN))
    assert list(doc) == ["joint_trajectory", "gun_events"]
    check_message(doc["joint_trajectory"], paper)
    assert doc["gun_events"] == [
        {"time_from_start": {"sec": 0, "nanosec": 0}, "state": True},
        {"time_from_start": {"sec": 2, "nanosec": 500_000_000}, "state": False},
        {"time_from_start": {"sec": 3, "nanosec": 4_000_000}, "state": True},
        {"time_from_start": {"sec": 9, "nanosec": 484_000_000}, "state": False},
    ]
    assert doc == trajectory_document(paper, GUN)


def test_empty_gun_events_still_give_the_document(stroke, tmp_path):
    doc = read_json(write_json(stroke, tmp_path / "p.json", gun_events=[]))
    assert doc["gun_events"] == []
    assert doc["joint_trajectory"] == trajectory_message(stroke)


def tricky_trajectory() -> Trajectory:
    """Three samples whose numbers repr without a decimal point or at the float extremes."""
    q = np.array(
        [[1e-05, -0.0, 1e16], [5e-324, 1.7976931348623157e308, -2.5e-10], [0.1, 1.0, -3.0]]
    )
    t = np.array([0.0, 0.004, 0.008])
    zeros = np.zeros(3)
    return Trajectory(t, zeros, zeros, np.zeros((3, 3)), q, q[::-1], -q, q, ("a", "b", "c"), 0.004)


def test_yaml_numbers_read_as_floats_by_pyyaml(tmp_path):
    """What ``ros2 topic pub`` does with the text: yaml.safe_load, floats must stay floats."""
    tr = tricky_trajectory()
    text = write_yaml(tr, tmp_path / "t.yaml").read_text()
    assert "1e-05" not in text and "1.0e-05" in text
    msg = yaml.safe_load(text)
    for point in msg["points"]:
        for key in ("positions", "velocities", "accelerations"):
            assert all(type(x) is float for x in point[key]), point[key]
    check_message(msg, tr)
    assert np.signbit(msg["points"][0]["positions"][1])  # -0.0 keeps its sign


def test_json_nests_as_a_follow_joint_trajectory_goal(tmp_path):
    """``"{trajectory: $(cat traj.json)}"``, as ros2 action send_goal parses it."""
    tr = tricky_trajectory()
    text = write_json(tr, tmp_path / "t.json").read_text()
    goal = yaml.safe_load("{trajectory: " + text + "}")
    check_message(goal["trajectory"], tr)
    assert json.loads(text) == goal["trajectory"]


def test_yaml_is_a_plain_block_document(stroke, tmp_path):
    lines = write_yaml(stroke, tmp_path / "t.yaml").read_text().splitlines()
    assert lines[0] == 'header: {stamp: {sec: 0, nanosec: 0}, frame_id: ""}'
    assert lines[1].startswith("joint_names: [")
    assert lines[2] == "points:"
    assert lines[3].startswith("- positions: [")
    assert lines[4].startswith("  velocities: [")
    assert lines[6] == "  time_from_start: {sec: 0, nanosec: 0}"
    assert len(lines) == 3 + 4 * len(stroke.t)


@pytest.mark.parametrize(
    ("events", "match"),
    [
        ([(0.3, True), (0.2, False)], "does not come after"),
        ([(0.3, True), (0.3, False)], "does not come after"),
        ([(-0.1, True)], "outside"),
        ([(100.0, True)], "outside"),
        ([(float("nan"), True)], "not finite"),
        ([(1.0,)], "not a pair"),
    ],
)
def test_bad_gun_events_are_refused_before_writing(stroke, tmp_path, events, match):
    for writer in (write_json, write_yaml, write_bag):
        out = tmp_path / f"p.{writer.__name__}.mcap"
        with pytest.raises(ValueError, match=match):
            writer(stroke, out, gun_events=events)
        assert not out.exists()
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- MCAP bag
def read_bag(path):
    """[(topic, msgtype, timestamp, message)] of a bag, in order, and its topic -> type."""
    store = typestore()
    with Reader(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        messages = [
            (c.topic, c.msgtype, t, store.deserialize_cdr(raw, c.msgtype))
            for c, t, raw in reader.messages()
        ]
    return messages, types


def check_bag_trajectory(message, tr: Trajectory) -> None:
    assert message.header.stamp.sec == 0 and message.header.stamp.nanosec == 0
    assert message.header.frame_id == ""
    assert list(message.joint_names) == list(tr.joint_names)
    assert len(message.points) == len(tr.t)
    for key, values in (("positions", tr.q), ("velocities", tr.qd), ("accelerations", tr.qdd)):
        np.testing.assert_array_equal(np.array([getattr(p, key) for p in message.points]), values)
    assert all(len(p.effort) == 0 for p in message.points)
    ns = [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in message.points]
    assert ns == expected_ns(tr)


@pytest.mark.parametrize("name", ["prog.mcap", "prog"])
def test_bag_round_trip(paper, tmp_path, name):
    out = write_bag(paper, tmp_path / name, gun_events=GUN)
    if name.endswith(".mcap"):
        assert out.is_file() and out.read_bytes()[:8] == b"\x89MCAP0\r\n"
    else:  # a rosbag2 bag directory, as ros2 bag record writes it
        assert sorted(p.name for p in out.iterdir()) == ["metadata.yaml", "prog.mcap"]
        meta = read_yaml(out / "metadata.yaml")["rosbag2_bagfile_information"]
        assert meta["storage_identifier"] == "mcap"
        assert meta["relative_file_paths"] == ["prog.mcap"]
        assert meta["message_count"] == 1 + len(GUN)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
    messages, types = read_bag(out)
    assert types == {
        TRAJECTORY_TOPIC: "trajectory_msgs/msg/JointTrajectory",
        GUN_TOPIC: "std_msgs/msg/Bool",
    }
    topic, _, stamp, trajectory = messages[0]
    assert (topic, stamp) == (TRAJECTORY_TOPIC, 0)
    check_bag_trajectory(trajectory, paper)
    gun = [(t, m.data) for topic, _, t, m in messages[1:] if topic == GUN_TOPIC]
    assert gun == [(round(time * 1e9), state) for time, state in GUN]
    assert len(messages) == 1 + len(GUN)


def test_bag_without_gun_events_has_only_the_trajectory(stroke, tmp_path):
    messages, types = read_bag(write_bag(stroke, tmp_path / "t.mcap"))
    assert types == {TRAJECTORY_TOPIC: "trajectory_msgs/msg/JointTrajectory"}
    assert len(messages) == 1
    check_bag_trajectory(messages[0][3], stroke)


def test_bag_directory_does_not_replace_other_things(stroke, tmp_path):
    folder = tmp_path / "results"
    folder.mkdir()
    (folder / "keep.txt").write_text("keep")
    with pytest.raises(OutputError, match="not a rosbag2 bag"):
        write_bag(stroke, folder)
    assert (folder / "keep.txt").read_text() == "keep"
    (tmp_path / "file").write_text("file")
    with pytest.raises(OutputError, match="is a file"):
        write_bag(stroke, tmp_path / "file")
    assert (tmp_path / "file").read_text() == "file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "results"]


# ---------------------------------------------------------------------- NPZ
def test_npz_round_trip_without_pickle(paper, tmp_path):
    gun = (np.arange(len(paper.t)) % 100 < 50).astype(np.int8)
    stroke_index = np.arange(len(paper.t)) // 600
    out = write_npz(paper, tmp_path / "traj.npz", extra={"gun": gun, "stroke": stroke_index})
    with np.load(out, allow_pickle=False) as data:
        assert data.files == [
            "t", "s", "v", "position", "q", "qd", "qdd", "qddd", "joint_names", "dt",
            "gun", "stroke",
        ]  # fmt: skip
        for name in ("t", "s", "v", "position", "q", "qd", "qdd", "qddd"):
            np.testing.assert_array_equal(data[name], getattr(paper, name))
            assert data[name].dtype == np.float64
        assert data["joint_names"].dtype.kind == "U"
        assert tuple(data["joint_names"].tolist()) == paper.joint_names
        assert data["dt"].shape == () and float(data["dt"]) == paper.dt
        np.testing.assert_array_equal(data["gun"], gun)
        assert data["gun"].dtype == np.int8
        np.testing.assert_array_equal(data["stroke"], stroke_index)
    with zipfile.ZipFile(out) as archive:
        assert {info.date_time for info in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda n: {"q": np.zeros(n)}, "name of a trajectory array"),
        (lambda n: {"gun": np.zeros(n + 1)}, "shape"),
        (lambda n: {"gun": np.array(1.0)}, "shape"),
        (lambda n: {"a/b": np.zeros(n)}, "plain name"),
        (lambda n: {"gun": np.array([object()] * n)}, "Python objects"),
    ],
)
def test_npz_refuses_bad_extra_arrays(stroke, tmp_path, make, match):
    with pytest.raises(ValueError, match=match):
        write_npz(stroke, tmp_path / "t.npz", extra=make(len(stroke.t)))
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- dispatcher
@pytest.mark.parametrize(
    ("name", "fmt"),
    [
        ("t.csv", "csv"),
        ("t.json", "json"),
        ("t.yaml", "yaml"),
        ("t.yml", "yaml"),
        ("t.mcap", "mcap"),
        ("t.npz", "npz"),
        ("dir.d/T.CSV", "csv"),
        ("run.2024.YML", "yaml"),
    ],
)
def test_format_for_by_extension(name, fmt):
    assert format_for(name) == fmt
    assert format_for(name, "npz") == "npz"  # the override wins


@pytest.mark.parametrize("name", ["t.txt", "t.csv.bak", "t", "-", "archive.tar.gz"])
def test_format_for_refuses_unknown_extensions(name):
    with pytest.raises(OutputError) as info:
        format_for(name)
    message = str(info.value)
    suffix = os.path.splitext(name)[1]
    assert (suffix in message) if suffix else ("no extension" in message)
    for choice in (".csv", ".json", ".yaml", ".yml", ".mcap", ".npz", *FORMATS):
        assert choice in message


def test_format_for_refuses_unknown_override():
    with pytest.raises(OutputError, match="'xml'") as info:
        format_for("t.csv", "xml")
    assert all(f in str(info.value) for f in FORMATS)


def test_write_trajectory_dispatches(stroke, tmp_path):
    gun = np.ones(len(stroke.t), dtype=int)
    events = [(0.0, True)]
    kw = {"extra": {"gun": gun}, "gun_events": events}
    table = read_csv(write_trajectory(stroke, tmp_path / "t.csv", **kw))
    np.testing.assert_array_equal(table.extra["gun"], gun)
    np.testing.assert_array_equal(table.trajectory.q, stroke.q)
    assert read_json(write_trajectory(stroke, tmp_path / "t.json", **kw)) == trajectory_document(
        stroke, events
    )
    assert read_yaml(write_trajectory(stroke, tmp_path / "t.yml", **kw)) == trajectory_document(
        stroke, events
    )
    messages, _ = read_bag(write_trajectory(stroke, tmp_path / "t.mcap", **kw))
    assert [(topic, t) for topic, _, t, _ in messages] == [(TRAJECTORY_TOPIC, 0), (GUN_TOPIC, 0)]
    with np.load(write_trajectory(stroke, tmp_path / "t.npz", **kw), allow_pickle=False) as data:
        np.testing.assert_array_equal(data["gun"], gun)
    # the format given wins over the extension; mcap without .mcap is a bag directory
    assert read_json(write_trajectory(stroke, tmp_path / "j.txt", "json")) == trajectory_message(
        stroke
    )
    assert (write_trajectory(stroke, tmp_path / "bag", "mcap") / "metadata.yaml").is_file()
    with pytest.raises(OutputError, match="'.txt'"):
        write_trajectory(stroke, tmp_path / "x.txt")
    assert not (tmp_path / "x.txt").exists()


# ---------------------------------------------------------------------- atomic writes
def write_as(fmt: str, tr: Trajectory, path, **kw):
    return write_trajectory(tr, path, "mcap" if fmt == "bag" else fmt, **kw)


FILE_FORMATS = [
    ("csv", "t.csv"),
    ("json", "t.json"),
    ("yaml", "t.yaml"),
    ("mcap", "t.mcap"),
    ("npz", "t.npz"),
]


@pytest.mark.parametrize(("fmt", "name"), FILE_FORMATS)
def test_interrupted_write_keeps_the_old_file(stroke, tmp_path, monkeypatch, fmt, name):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    scratch = tmp_path / "scratch"  # the system temporary folder, for the bag's build
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    out = out_dir / name
    out.write_bytes(b"old\n")

    def fail(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(KeyboardInterrupt):
        write_as(fmt, stroke, out, gun_events=GUN[:1])
    assert out.read_bytes() == b"old\n"
    assert [p.name for p in out_dir.iterdir()] == [name]
    assert list(scratch.iterdir()) == []


def test_interrupted_bag_directory_keeps_the_old_bag(stroke, tmp_path, monkeypatch):
    bag = write_bag(stroke, tmp_path / "bag", gun_events=GUN[:1])
    before = {p.name: p.read_bytes() for p in bag.iterdir()}

    def fail(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(KeyboardInterrupt):
        write_bag(stroke, bag)  # a different bag: no gun topic
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["bag"]


@pytest.mark.parametrize(("fmt", "name"), [*FILE_FORMATS, ("bag", "t")])
def test_same_trajectory_gives_the_same_bytes(stroke, tmp_path, fmt, name):
    def content(path):
        if path.is_dir():
            return {p.name: p.read_bytes() for p in sorted(path.iterdir())}
        return path.read_bytes()

    kw = {"gun_events": GUN[:1], "extra": {"gun": (stroke.t > 0).astype(int)}}
    runs = []
    for run in ("a", "b"):  # two folders, and twice over the same output in each
        (tmp_path / run).mkdir()
        runs.append(content(write_as(fmt, stroke, tmp_path / run / name, **kw)))
        runs.append(content(write_as(fmt, stroke, tmp_path / run / name, **kw)))
    assert runs[0] == runs[1] == runs[2] == runs[3]
