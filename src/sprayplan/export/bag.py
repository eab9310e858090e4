"""The trajectory as a ROS 2 bag with MCAP storage, written by the pure-Python ``rosbags``.

Content (rosbag2 format version 8, CDR, ``rosbags`` typestore of ROS 2 Jazzy):

* ``/sprayplan/joint_trajectory``, ``trajectory_msgs/msg/JointTrajectory``: one message at
  timestamp 0, the message of :func:`sprayplan.export.ros.trajectory_message` (positions,
  velocities and accelerations at every sample, ``time_from_start`` in whole nanoseconds);
* ``/sprayplan/gun``, ``std_msgs/msg/Bool``, only for a paint program: one message per gun
  switch, stamped with its time from the start [ns] (``data`` is the state after it).

File or directory. A path ending in ``.mcap`` (and ``-``, standard output) gets a single,
self-contained MCAP file: it holds the schemas, the channels, an index and rosbag2's own
metadata record, so ``ros2 bag play traj.mcap`` (rosbag2 asks the storage plugin for the
metadata when there is no ``metadata.yaml``; ROS 2 Humble needs
``ros-humble-rosbag2-storage-mcap``), ``ros2 bag info``, Foxglove, the ``mcap`` CLI and
``rosbags.rosbag2.Reader`` all open it. This is what ``--out traj.mcap`` asks for, and one file
is what the atomic write of :func:`~sprayplan.export.atomic.write_output` covers. Any other
path gets a rosbag2 bag directory, the layout ``ros2 bag record -o traj`` produces and every
rosbag2 version reads: ``traj/metadata.yaml`` beside ``traj/traj.mcap``, filled under a
temporary name and moved into place whole
(:func:`~sprayplan.export.atomic.write_directory`). ``ros2 bag reindex`` turns a lone file
into such a directory when a tool insists on one.

The bag plays the messages at their stamps: ``ros2 bag play traj.mcap --remap
/sprayplan/joint_trajectory:=/joint_trajectory_controller/joint_trajectory`` sends the
trajectory (the robot must be at its first point) and then switches the gun in step with it.
The single trajectory message goes out as soon as playback starts: give the player's
publisher time to be matched (``--delay 1``) so that the controller does not miss it.

Same bytes on rerun: the ``rosbags`` MCAP writer stamps no wall-clock time, no random id and
no CRC (all zero); the bag's start time is that of its first message (0). Two things it does
record: the writer (``rosbags-<version>``) and the storage file's name (rosbag2's metadata,
embedded in the file and in ``metadata.yaml``, lists it). So the same trajectory written to
the same name with the same ``rosbags`` gives the same bytes; ``a.mcap`` and ``b.mcap``
differ in those few name bytes only.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from ..errors import OutputError
from ..planning.trajectory import Trajectory
from .atomic import STDOUT, write_directory, write_output
from .ros import GunEvents, gun_events_ns, nanoseconds

__all__ = [
    "TRAJECTORY_TOPIC",
    "GUN_TOPIC",
    "BAG_VERSION",
    "write_bag",
    "bag_messages",
    "typestore",
]

TRAJECTORY_TOPIC = "/sprayplan/joint_trajectory"
"""Topic of the JointTrajectory message."""

GUN_TOPIC = "/sprayplan/gun"
"""Topic of the gun state, ``std_msgs/msg/Bool``."""

BAG_VERSION = 8
"""rosbag2 metadata version: 8 keeps the QoS profiles in the layout Humble to Jazzy read."""

_TRAJECTORY_TYPE = "trajectory_msgs/msg/JointTrajectory"
_BOOL_TYPE = "std_msgs/msg/Bool"
_NS_PER_S = 1_000_000_000


def typestore() -> Any:
    """The ``rosbags`` typestore of the messages (ROS 2 Jazzy's definitions).

    ``rosbags`` is imported here, not with the module: it takes about 50 ms, which only a
    bag export should pay.
    """
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def bag_messages(
    trajectory: Trajectory, gun_events: GunEvents | None = None, frame_id: str = ""
) -> Iterator[tuple[str, str, int, Any]]:
    """The bag's messages in order: (topic, message type, timestamp [ns], message object).

    The objects are ``rosbags`` messages of :func:`typestore`.

    Raises:
        ValueError: a gun event is invalid (see :func:`sprayplan.export.ros.gun_events_ns`).
    """
    events = gun_events_ns(gun_events or (), trajectory)
    store = typestore()
    types = store.types
    tr = trajectory
    duration, point, time = (
        types["builtin_interfaces/msg/Duration"],
        types["trajectory_msgs/msg/JointTrajectoryPoint"],
        types["builtin_interfaces/msg/Time"],
    )
    q, qd, qdd = (np.ascontiguousarray(a, dtype=np.float64) for a in (tr.q, tr.qd, tr.qdd))
    no_effort = np.zeros(0, dtype=np.float64)
    points = [
        point(
            positions=q[k],
            velocities=qd[k],
            accelerations=qdd[k],
            effort=no_effort,
            time_from_start=duration(sec=ns // _NS_PER_S, nanosec=ns % _NS_PER_S),
        )
        for k, ns in enumerate(nanoseconds(tr.t).tolist())
    ]
    header = types["std_msgs/msg/Header"](stamp=time(sec=0, nanosec=0), frame_id=str(frame_id))
    message = types[_TRAJECTORY_TYPE](
        header=header, joint_names=[str(n) for n in tr.joint_names], points=points
    )
    yield TRAJECTORY_TOPIC, _TRAJECTORY_TYPE, 0, message
    gun = types[_BOOL_TYPE]
    for ns, state in events:
        yield GUN_TOPIC, _BOOL_TYPE, ns, gun(data=state)


def write_bag(
    trajectory: Trajectory,
    path: str | os.PathLike[str],
    *,
    gun_events: GunEvents | None = None,
    frame_id: str = "",
) -> Path:
    """Write the trajectory (and the gun events) as a ROS 2 bag with MCAP storage.

    Args:
        trajectory: the trajectory.
        path: ``*.mcap`` or ``-`` for a single MCAP file; any other path for a bag directory
            (see the module docstring). An existing file, or an existing bag directory
            (one with a ``metadata.yaml``), is replaced whole.
        gun_events: (time [s], state) of each gun switch, published on :data:`GUN_TOPIC`;
            ``None`` (or empty) for no gun topic.
        frame_id: the trajectory header's frame.

    Returns:
        The path written (the file, or the bag directory).

    Raises:
        OutputError: the output cannot be written, or the directory path names a file or a
            directory that is not a rosbag2 bag; the old output is then left untouched.
        ValueError: a gun event is invalid.
    """
    messages = list(bag_messages(trajectory, gun_events, frame_id))
    text = os.fspath(path)
    if text == STDOUT or text.lower().endswith(".mcap"):
        return _write_file(messages, Path(text))
    return _write_directory(messages, Path(text))


def _fill_bag(messages: list[tuple[str, str, int, Any]], bag: Path) -> None:
    """Write the bag directory ``bag`` (not existing yet): metadata.yaml + ``<name>.mcap``."""
    store = typestore()
    from rosbags.rosbag2 import StoragePlugin, Writer

    writer = Writer(bag, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    with writer:
        connections: dict[str, Any] = {}
        for topic, msgtype, timestamp, message in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], timestamp, store.serialize_cdr(message, msgtype))


def _write_file(messages: list[tuple[str, str, int, Any]], target: Path) -> Path:
    # rosbags writes a bag directory: build it aside, then copy its one storage file out
    # through write_output (atomic, devices, stdout). The file inside is named after the
    # target, as rosbag2's own metadata record in it says.
    stem = Path(target.name).stem if target.name and os.fspath(target) != STDOUT else ""
    with tempfile.TemporaryDirectory(prefix=".sprayplan-bag.") as tmp:
        bag = Path(tmp) / (stem or "trajectory")
        _fill_bag(messages, bag)
        storage = bag / f"{bag.name}.mcap"

        def write(f: BinaryIO) -> None:
            with open(storage, "rb") as src:
                while chunk := src.read(1 << 20):
                    f.write(chunk)

        return write_output(target, write)


def _write_directory(messages: list[tuple[str, str, int, Any]], target: Path) -> Path:
    if not target.name or target.name in (".", ".."):
        raise OutputError(f"bag directory {target} has no name; give one, e.g. traj.mcap")
    if target.exists() and not target.is_dir():
        raise OutputError(f"bag directory {target} is a file; give a new name or a .mcap file")
    if target.is_dir() and not (target / "metadata.yaml").is_file():
        raise OutputError(
            f"{target} is a directory but not a rosbag2 bag (no metadata.yaml); "
            "not replacing it: give a new name or a .mcap file"
        )

    def fill(folder: Path) -> None:
        # rosbags creates the bag directory itself: write it inside, then lift its files up
        inner = folder / target.name
        _fill_bag(messages, inner)
        for item in sorted(inner.iterdir()):
            os.replace(item, folder / item.name)
        inner.rmdir()
        for item in sorted(folder.iterdir()):
            _fsync_file(item)

    write_directory(target, fill)
    return target


def _fsync_file(path: Path) -> None:
    """Flush a file to disk before the directory holding it is renamed into place."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
