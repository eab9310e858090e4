r"""The trajectory as a ROS 2 ``trajectory_msgs/msg/JointTrajectory``, in JSON or YAML.

Layout. Without gun events the file *is* the message, ready for the ROS 2 tools::

    header: {stamp: {sec: 0, nanosec: 0}, frame_id: ""}
    joint_names: ["joint_1", "joint_2", ...]
    points:
    - positions: [...]            # q [rad or m], one value per joint
      velocities: [...]           # qd [rad/s or m/s]
      accelerations: [...]        # qdd [rad/s^2 or m/s^2]
      time_from_start: {sec: 0, nanosec: 4000000}

Every point carries positions, velocities and accelerations, so the
``joint_trajectory_controller`` interpolates quintically between the samples.
``time_from_start`` is the sample time ``t`` as whole nanoseconds, ``round(t * 1e9)``: at
``t = k dt`` this is exactly ``k * round(dt * 1e9)`` (4 ms gives 4,000,000 ns steps). The
header stamp is zero, which the controller reads as "start on arrival".

A paint program's gun events (time [s], on/off) do not fit in the message. With
``gun_events`` the file is a document of two keys instead::

    joint_trajectory: <the message above>
    gun_events:
    - time_from_start: {sec: 1, nanosec: 250000000}
      state: true

ROS tools reject keys that are not message fields, so take the message out first, e.g.
``yq .joint_trajectory traj.yaml`` or ``yaml.safe_load(f)["joint_trajectory"]``.
:func:`trajectory_message` and :func:`trajectory_document` give the two forms as dicts.

Publishing (the robot must already be at the first point; ``--once``: the default of
``ros2 topic pub`` is to republish every second, which would restart the motion)::

    ros2 topic pub --once -w 1 /joint_trajectory_controller/joint_trajectory \
        trajectory_msgs/msg/JointTrajectory "$(cat traj.yaml)"

or as the goal of the controller's action (JSON is YAML, so it nests in the goal)::

    ros2 action send_goal /joint_trajectory_controller/follow_joint_trajectory \
        control_msgs/action/FollowJointTrajectory "{trajectory: $(cat traj.json)}"

A single command-line argument is limited to 128 KiB on Linux (``MAX_ARG_STRLEN``), which a
trajectory of more than about 270 samples of six joints exceeds ("Argument list too long"): use
``ros2 topic pub --yaml-file traj.yaml`` where ros2cli has it, play the MCAP export
(:mod:`sprayplan.export.bag`), or fill the message in Python with
``rosidl_runtime_py.set_message_fields(msg, yaml.safe_load(f))``.

Numbers. Every float is written in the shortest form that reads back to the same float,
with a decimal point always present (``1.0e-05``, not ``1e-05``): YAML 1.1 parsers such as
PyYAML, which the ROS 2 command line uses, read ``1e-05`` as a string. So JSON and YAML
readers both give back exactly ``trajectory.q``, ``qd`` and ``qdd``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from ..planning.trajectory import Trajectory
from .atomic import write_output

__all__ = [
    "GunEvents",
    "trajectory_message",
    "trajectory_document",
    "write_json",
    "write_yaml",
    "nanoseconds",
    "gun_events_ns",
]

GunEvents = Sequence[tuple[float, bool]]
"""Gun switching events: (time from the start [s], gun open after it)."""

_NS_PER_S = 1_000_000_000


def nanoseconds(t: np.ndarray) -> np.ndarray:
    """Times ``t`` [s] as whole nanoseconds, ``round(t * 1e9)`` (int64, halves to even)."""
    t = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError("times must be finite and >= 0")
    return np.rint(t * 1e9).astype(np.int64)


def _duration(ns: int) -> dict[str, int]:
    """A ``builtin_interfaces/msg/Duration`` of ``ns`` >= 0 nanoseconds."""
    sec, nanosec = divmod(int(ns), _NS_PER_S)
    return {"sec": sec, "nanosec": nanosec}


def gun_events_ns(gun_events: GunEvents, trajectory: Trajectory) -> list[tuple[int, bool]]:
    """Check gun events against the trajectory; return them as (time [ns], state).

    Raises:
        ValueError: a time is not finite, is outside ``[0, duration]``, or does not come
            after the one before it (in whole nanoseconds); or an event is not a pair.
    """
    events = []
    end = int(nanoseconds(trajectory.t[-1:])[0])
    for i, event in enumerate(gun_events):
        try:
            time, state = event
        except (TypeError, ValueError):
            raise ValueError(f"gun event {i} is {event!r}, not a pair (time [s], state)") from None
        time = float(time)
        if not math.isfinite(time):
            raise ValueError(f"gun event {i}: time {time} is not finite")
        ns = round(time * 1e9)
        if not 0 <= ns <= end:
            raise ValueError(
                f"gun event {i}: time {time} s is outside the trajectory [0, {end / 1e9} s]"
            )
        if events and ns <= events[-1][0]:
            raise ValueError(
                f"gun event {i}: time {time} s does not come after event {i - 1} "
                f"({events[-1][0] / 1e9} s)"
            )
        events.append((ns, bool(state)))
    return events


def trajectory_message(trajectory: Trajectory, frame_id: str = "") -> dict[str, Any]:
    """The trajectory as a ``trajectory_msgs/msg/JointTrajectory``, as plain Python values.

    Args:
        trajectory: the trajectory.
        frame_id: the header's frame (empty: the controller ignores it).

    Returns:
        ``{"header", "joint_names", "points"}`` with one point per sample: ``positions``,
        ``velocities``, ``accelerations`` (lists of floats, one per joint) and
        ``time_from_start`` (``{"sec", "nanosec"}``, ints).
    """
    tr = trajectory
    ns = nanoseconds(tr.t).tolist()
    q, qd, qdd = (np.asarray(a, dtype=float).tolist() for a in (tr.q, tr.qd, tr.qdd))
    points = [
        {
            "positions": p,
            "velocities": v,
            "accelerations": a,
            "time_from_start": _duration(n),
        }
        for p, v, a, n in zip(q, qd, qdd, ns, strict=True)
    ]
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": str(frame_id)},
        "joint_names": [str(name) for name in tr.joint_names],
        "points": points,
    }


def trajectory_document(
    trajectory: Trajectory, gun_events: GunEvents | None = None, frame_id: str = ""
) -> dict[str, Any]:
    """The message beside the gun events: ``{"joint_trajectory", "gun_events"}``.

    ``gun_events`` is a list of ``{"time_from_start": {"sec", "nanosec"}, "state": bool}``
    (empty without events). See :func:`gun_events_ns` for the checks.
    """
    events = gun_events_ns(gun_events or (), trajectory)
    return {
        "joint_trajectory": trajectory_message(trajectory, frame_id),
        "gun_events": [{"time_from_start": _duration(ns), "state": st} for ns, st in events],
    }


def _content(trajectory: Trajectory, gun_events: GunEvents | None, frame_id: str) -> dict[str, Any]:
    """The message alone without gun events, else the document."""
    if gun_events is None:
        return trajectory_message(trajectory, frame_id)
    return trajectory_document(trajectory, gun_events, frame_id)


def write_json(
    trajectory: Trajectory,
    path: str | os.PathLike[str],
    *,
    gun_events: GunEvents | None = None,
    frame_id: str = "",
) -> Path:
    """Write the JointTrajectory (or, with gun events, the document) as JSON, atomically.

    One point per line. See the module docstring for the layout and how to publish it.

    Args:
        trajectory: the trajectory.
        path: the output file, or ``-`` for standard output.
        gun_events: (time [s], state) of each gun switch; ``None`` writes the message alone.
        frame_id: the header's frame.

    Returns:
        The path written.

    Raises:
        OutputError: the file cannot be written; an existing file is then left untouched.
        ValueError: a gun event is invalid (see :func:`gun_events_ns`).
    """
    text = _json(_content(trajectory, gun_events, frame_id), "") + "\n"
    data = text.encode("ascii")

    def write(f: BinaryIO) -> None:
        f.write(data)

    return write_output(path, write)


def write_yaml(
    trajectory: Trajectory,
    path: str | os.PathLike[str],
    *,
    gun_events: GunEvents | None = None,
    frame_id: str = "",
) -> Path:
    """Write the JointTrajectory (or, with gun events, the document) as YAML, atomically.

    Block style, one line per field of a point, the numbers of a field on one line. See the
    module docstring for the layout and how to publish it.

    Args:
        trajectory: the trajectory.
        path: the output file, or ``-`` for standard output.
        gun_events: (time [s], state) of each gun switch; ``None`` writes the message alone.
        frame_id: the header's frame.

    Returns:
        The path written.

    Raises:
        OutputError: the file cannot be written; an existing file is then left untouched.
        ValueError: a gun event is invalid (see :func:`gun_events_ns`).
    """
    lines = _yaml(_content(trajectory, gun_events, frame_id), "")
    data = ("\n".join(lines) + "\n").encode("ascii")

    def write(f: BinaryIO) -> None:
        f.write(data)

    return write_output(path, write)


# ---------------------------------------------------------------------- emitters
# Both emitters take the plain values of trajectory_message (dict, list, str, bool, int,
# float) and write them so that json.loads / yaml.safe_load give back the same values.


def _float(x: float) -> str:
    """The shortest text that reads back to ``x``, always with a decimal point."""
    if not math.isfinite(x):
        raise ValueError(f"cannot write the non-finite number {x}")
    text = repr(x)
    if "." not in text and "e" in text:
        text = text.replace("e", ".0e", 1)  # 1e-05 -> 1.0e-05 (YAML 1.1 needs the point)
    return text


def _flow(value: Any, quote_keys: bool) -> str:
    """``value`` on one line: a JSON value, which is also a YAML flow node."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, str):
        return json.dumps(value)  # ASCII, double-quoted: the same string in YAML
    if isinstance(value, dict):
        items = (
            f"{json.dumps(k) if quote_keys else k}: {_flow(v, quote_keys)}"
            for k, v in value.items()
        )
        return "{" + ", ".join(items) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_flow(v, quote_keys) for v in value) + "]"
    raise TypeError(f"cannot write a {type(value).__name__}")


def _is_records(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _is_tall(value: Any) -> bool:
    """True for a mapping that holds a list of mappings, at any depth (written on many lines)."""
    if _is_records(value):
        return True
    return isinstance(value, dict) and any(_is_tall(v) for v in value.values())


def _json(value: Any, indent: str) -> str:
    """JSON with one record of a list of mappings per line, everything else compact."""
    inner = indent + "  "
    if isinstance(value, dict) and _is_tall(value):
        items = (f"{inner}{json.dumps(k)}: {_json(v, inner)}" for k, v in value.items())
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if _is_records(value):
        return "[\n" + ",\n".join(inner + _flow(v, True) for v in value) + "\n" + indent + "]"
    return _flow(value, True)


def _yaml(mapping: dict[str, Any], indent: str) -> list[str]:
    """Block-style YAML lines of ``mapping``; lists of scalars and small mappings in flow."""
    lines = []
    for key, value in mapping.items():
        if _is_records(value):
            lines.append(f"{indent}{key}:")
            for record in value:
                body = _yaml(record, indent + "  ")
                lines.append(f"{indent}- {body[0][len(indent) + 2 :]}")
                lines.extend(body[1:])
        elif isinstance(value, dict) and _is_tall(value):
            lines.append(f"{indent}{key}:")
            lines.extend(_yaml(value, indent + "  "))
        else:
            lines.append(f"{indent}{key}: {_flow(value, False)}")
    return lines
