"""Scenario files in, trajectories out: loading and validating YAML scenarios, writing CSV.

A scenario file names the robot, the limits and the path (see ``scenarios/`` and the README).
:func:`load_scenario` checks every field and converts it to SI units; each user error raises
a :class:`~sprayplan.errors.SprayPlanError` whose one-line message names the field (dotted, as
``limits.speed`` or ``path.waypoints[3].xyz``, waypoints counted from 0 as in the file's list)
and, where it can, the line of the file. Fixable oddities (a non-unit quaternion, a repeated
waypoint) are corrected with a :class:`UserWarning` instead.

:func:`write_csv` writes a trajectory atomically (temporary file, ``fsync``, ``os.replace``):
the output file is either the complete new trajectory or untouched.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import secrets
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml
from scipy.spatial.transform import Rotation

from .errors import OutputError, RobotError, ScenarioError, SprayPlanError
from .limits import Limits
from .path import CartesianPath
from .planner import Method, Plan, PlannerSettings
from .robot import Robot
from .robots import BUILTINS, load_builtin
from .trajectory import Trajectory

__all__ = [
    "METHODS",
    "Scenario",
    "load_scenario",
    "plan_scenario",
    "check_output_path",
    "write_csv",
    "csv_header",
    "format_summary",
]

#: Every value of ``method`` (scenario field and ``--method``).
METHODS: tuple[str, ...] = ("lookahead", "lookahead-paper", "linear", "toppra")

_TOP_REQUIRED = ("robot", "limits", "path")
_TOP_OPTIONAL = ("tcp_frame", "tool", "seed_q_deg", "sample_time", "output_dt", "method")
_LIMITS_REQUIRED = ("speed", "joint_acceleration_deg")
_LIMITS_OPTIONAL = ("joint_velocity_deg", "joint_jerk_deg")
_TOOL_OPTIONAL = ("xyz", "rpy_deg", "quat_wxyz")
_WAYPOINT_REQUIRED = ("xyz",)
_WAYPOINT_OPTIONAL = ("quat_wxyz", "rpy_deg")

_MAX_OUTPUT_DT = 0.1  # s: a controller period longer than this is certainly a typo
_MAX_SAMPLES = 2_000_000  # path or output samples: beyond this the run would not fit in memory
_QUAT_NORM_TOL = 1e-3  # a quaternion further than this from unit norm is normalised with a warning


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario, in SI units.

    Attributes:
        name: the file stem.
        source: the scenario file.
        robot: the robot, its TCP frame at the gun tip (tool offset applied).
        path: the TCP path through the waypoints.
        limits: TCP speed [m/s] and joint limits [rad/s, rad/s^2, rad/s^3].
        settings: planner settings (``sample_time``, ``output_dt``, the look-ahead variant).
        seed_q: (n,) IK seed for the first waypoint [rad], or ``None`` for the robot's home.
        method: one of :data:`METHODS`.
    """

    name: str
    source: Path
    robot: Robot
    path: CartesianPath
    limits: Limits
    settings: PlannerSettings
    seed_q: np.ndarray | None
    method: str = "lookahead"


# ---------------------------------------------------------------------- YAML
class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """Safe loader that also reads ``1e-3`` as a number (YAML 1.1 wants ``1.0e-3``)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)

_Key = str | int


def _field_name(keys: Sequence[_Key]) -> str:
    out = ""
    for k in keys:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out


class _Reader:
    """Checks values of the parsed document; errors carry the field name and the file line."""

    def __init__(self, root: yaml.Node | None) -> None:
        self.root = root

    def line(self, keys: Sequence[_Key]) -> int | None:
        """Line (1-based) of the field ``keys``, or of its nearest present parent key."""
        node, line = self.root, None
        for k in keys:
            if isinstance(node, yaml.MappingNode):
                for key_node, value_node in node.value:
                    if isinstance(key_node, yaml.ScalarNode) and key_node.value == str(k):
                        line, node = key_node.start_mark.line + 1, value_node
                        break
                else:
                    return line
            elif isinstance(node, yaml.SequenceNode) and isinstance(k, int):
                if not 0 <= k < len(node.value):
                    return line
                node = node.value[k]
                line = node.start_mark.line + 1
            else:
                return line
        return line

    def fail(self, keys: Sequence[_Key], value: object, reason: str) -> ScenarioError:
        line = self.line(keys)
        where = f" (line {line})" if line is not None and keys else ""
        return ScenarioError(_field_name(keys), value, reason + where)

    def mapping(
        self,
        value: object,
        keys: Sequence[_Key],
        required: Sequence[str],
        optional: Sequence[str],
    ) -> dict[str, Any]:
        what = _field_name(keys) or "the scenario"
        if not isinstance(value, dict):
            raise self.fail(keys, value, f"must be a mapping of fields, got {_describe(value)}")
        valid = tuple(required) + tuple(optional)
        for k in value:
            if k not in valid:
                raise self.fail(
                    [*keys, str(k)],
                    value[k],
                    f"unknown field in {what}; valid fields: {', '.join(valid)}",
                )
        for k in required:
            if k not in value or value[k] is None:
                raise self.fail([*keys, k], None, "required field is missing")
        return value

    def number(
        self, value: object, keys: Sequence[_Key], unit: str, *, positive: bool = True
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(keys, value, f"must be a number [{unit}], got {_describe(value)}")
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise self.fail(keys, value, f"must be a finite number [{unit}], got {value}")
        if positive and not x > 0:
            raise self.fail(keys, value, f"must be > 0 [{unit}], got {value}")
        return x

    def numbers(
        self,
        value: object,
        keys: Sequence[_Key],
        length: int,
        unit: str,
        what: str,
        *,
        positive: bool = False,
    ) -> np.ndarray:
        if not isinstance(value, list):
            raise self.fail(
                keys, value, f"must be a list of {what} [{unit}], got {_describe(value)}"
            )
        if len(value) != length:
            raise self.fail(
                keys, value, f"needs {length} values ({what}) [{unit}], got {len(value)}"
            )
        return np.array(
            [self.number(x, [*keys, i], unit, positive=positive) for i, x in enumerate(value)]
        )

    def per_joint(
        self, value: object, keys: Sequence[_Key], robot: Robot, unit: str
    ) -> float | np.ndarray:
        if isinstance(value, list):
            n = robot.n_joints
            if len(value) != n:
                raise self.fail(
                    keys,
                    value,
                    f"needs one value or {n} values (one per joint of robot {robot.name}, which "
                    f"has {n} joints), got {len(value)}",
                )
            return np.array([self.number(x, [*keys, i], unit) for i, x in enumerate(value)])
        return self.number(value, keys, unit)

    def string(self, value: object, keys: Sequence[_Key], what: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(keys, value, f"must be {what}, got {_describe(value)}")
        return value.strip()

    def check_duplicate_keys(self, node: yaml.Node | None, keys: list[_Key]) -> None:
        """YAML silently keeps the last of two equal keys; a scenario must not."""
        if isinstance(node, yaml.MappingNode):
            seen: dict[str, int] = {}
            for key_node, value_node in node.value:
                name = str(key_node.value)
                line = key_node.start_mark.line + 1
                if name in seen:
                    raise ScenarioError(
                        _field_name([*keys, name]),
                        None,
                        f"given twice (lines {seen[name]} and {line})",
                    )
                seen[name] = line
                self.check_duplicate_keys(value_node, [*keys, name])
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                self.check_duplicate_keys(item, [*keys, i])


def _describe(value: object) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"the text {value!r}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of {len(value)} items"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    return f"{type(value).__name__} {value!r}"


def _read_yaml(path: Path) -> tuple[object, yaml.Node | None]:
    """Parse the file; returns the data and the node tree (for line numbers)."""
    if not path.exists():
        raise ScenarioError("", str(path), f"scenario file not found: {path}")
    if path.is_dir():
        raise ScenarioError("", str(path), f"scenario path is a directory, not a file: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("", str(path), f"{path} is not a text (UTF-8) file") from None
    except OSError as exc:
        raise ScenarioError("", str(path), f"cannot read {path}: {exc.strerror}") from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        data = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError("", str(path), f"{path} is not valid YAML{where}: {problem}") from None
    finally:
        loader.dispose()
    if data is None:
        raise ScenarioError("", str(path), f"scenario file {path} is empty")
    return data, node


# ---------------------------------------------------------------------- scenario
def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read, validate and convert a scenario file.

    Args:
        path: the YAML scenario; a URDF named in it is relative to this file.

    Returns:
        The scenario, in SI units.

    Raises:
        ScenarioError: the file is missing, not YAML, or a field is unknown, missing, of the
            wrong type or out of range (``field`` holds its dotted name, ``value`` the value).
        RobotError: the robot cannot be loaded (unknown name, URDF missing or unusable,
            no such TCP frame, not a serial chain).
        PathError: the waypoints do not make a path (e.g. all at the same point).
    """
    source = Path(path)
    data, node = _read_yaml(source)
    rd = _Reader(node)
    if not isinstance(data, dict):
        raise rd.fail(
            [],
            data,
            f"the top level of {source} must be a mapping of fields, got {_describe(data)}",
        )
    rd.check_duplicate_keys(node, [])
    top = rd.mapping(data, [], _TOP_REQUIRED, _TOP_OPTIONAL)

    robot = _load_robot(rd, top, source.resolve().parent)
    n = robot.n_joints

    seed_q = None
    if top.get("seed_q_deg") is not None:
        seed_q = np.radians(
            rd.numbers(
                top["seed_q_deg"],
                ["seed_q_deg"],
                n,
                "deg",
                f"joint positions, one per joint of {robot.name}",
            )
        )

    lim = rd.mapping(top["limits"], ["limits"], _LIMITS_REQUIRED, _LIMITS_OPTIONAL)
    speed = rd.number(lim["speed"], ["limits", "speed"], "m/s")
    acc = rd.per_joint(
        lim["joint_acceleration_deg"], ["limits", "joint_acceleration_deg"], robot, "deg/s^2"
    )
    vel = jerk = None
    if lim.get("joint_velocity_deg") is not None:
        vel = rd.per_joint(
            lim["joint_velocity_deg"], ["limits", "joint_velocity_deg"], robot, "deg/s"
        )
    if lim.get("joint_jerk_deg") is not None:
        jerk = rd.per_joint(lim["joint_jerk_deg"], ["limits", "joint_jerk_deg"], robot, "deg/s^3")
    limits = Limits.for_robot(
        robot,
        speed,
        np.radians(acc),
        None if vel is None else np.radians(vel),
        None if jerk is None else np.radians(jerk),
    )

    sample_time = output_dt = 0.004
    if top.get("sample_time") is not None:
        sample_time = rd.number(top["sample_time"], ["sample_time"], "s")
    if top.get("output_dt") is not None:
        output_dt = rd.number(top["output_dt"], ["output_dt"], "s")
    method = "lookahead"
    if top.get("method") is not None:
        method = rd.string(top["method"], ["method"], f"one of {', '.join(METHODS)}")
        if method not in METHODS:
            raise rd.fail(
                ["method"], method, f"unknown method {method!r}; valid: {', '.join(METHODS)}"
            )

    cart = _load_path(rd, top["path"])
    _check_timing(rd, cart, speed, sample_time, output_dt)
    settings = PlannerSettings(
        sample_time=sample_time,
        output_dt=output_dt,
        method=Method(method) if method in (m.value for m in Method) else Method.LOOKAHEAD,
    )
    return Scenario(
        name=source.stem,
        source=source,
        robot=robot,
        path=cart,
        limits=limits,
        settings=settings,
        seed_q=seed_q,
        method=method,
    )


def _load_robot(rd: _Reader, top: dict[str, Any], base: Path) -> Robot:
    name = rd.string(top["robot"], ["robot"], "a built-in robot name or a URDF path")
    tcp_frame = None
    if top.get("tcp_frame") is not None:
        tcp_frame = rd.string(top["tcp_frame"], ["tcp_frame"], "a frame name of the URDF")
    tool = None
    if top.get("tool") is not None:
        tool_fields = rd.mapping(top["tool"], ["tool"], (), _TOOL_OPTIONAL)
        xyz = np.zeros(3)
        if tool_fields.get("xyz") is not None:
            xyz = rd.numbers(tool_fields["xyz"], ["tool", "xyz"], 3, "m", "x, y, z")
        rot = _orientation(rd, tool_fields, ["tool"], required=False)
        tool = pin.SE3(rot.as_matrix(), xyz)
    if name in BUILTINS:
        return load_builtin(name, tcp_frame, tool)
    urdf = base / Path(name).expanduser()  # an absolute path stays as it is
    looks_like_file = (
        name.lower().endswith((".urdf", ".xml")) or "/" in name or "\\" in name or urdf.exists()
    )
    if not looks_like_file:
        return load_builtin(name)  # raises RobotError listing the built-in names
    if urdf.is_file():
        links = _urdf_links(urdf)
        if tcp_frame is None:
            raise rd.fail(
                ["tcp_frame"],
                None,
                "required when the robot is a URDF file (the frame the "
                f"gun is mounted on); links in {urdf.name}: {', '.join(links)}",
            )
    # a missing or unreadable file: Robot.from_urdf says so before it looks for the frame
    return Robot.from_urdf(urdf, tcp_frame or "", tool)


def _urdf_links(urdf: Path) -> list[str]:
    """Link names of a URDF; a file that is not URDF at all is reported here, in one line.

    (The URDF parser under pinocchio prints its own diagnosis to stderr, past Python.)
    """
    try:
        root = ET.parse(urdf).getroot()
    except OSError:
        return []  # Robot.from_urdf reports it
    except ET.ParseError as exc:
        line = exc.position[0]
        raise RobotError(f"cannot read URDF {urdf}: not valid XML (line {line})") from None
    if root.tag != "robot":
        raise RobotError(f"cannot read URDF {urdf}: its root element is <{root.tag}>, not <robot>")
    links = [str(e.get("name")) for e in root.iter("link")]
    if not links:
        raise RobotError(f"cannot read URDF {urdf}: it has no <link> element")
    return links


def _orientation(
    rd: _Reader, fields: dict[str, Any], keys: list[_Key], *, required: bool
) -> Rotation:
    has_quat = fields.get("quat_wxyz") is not None
    has_rpy = fields.get("rpy_deg") is not None
    what = _field_name(keys)
    if has_quat and has_rpy:
        raise rd.fail(keys, fields, "gives both quat_wxyz and rpy_deg; give only one")
    if has_rpy:
        rpy = rd.numbers(
            fields["rpy_deg"],
            [*keys, "rpy_deg"],
            3,
            "deg",
            "roll, pitch, yaw",
        )
        return Rotation.from_euler("xyz", rpy, degrees=True)
    if has_quat:
        wxyz = rd.numbers(fields["quat_wxyz"], [*keys, "quat_wxyz"], 4, "-", "w, x, y, z")
        norm = float(np.linalg.norm(wxyz))
        if norm < 1e-9:
            raise rd.fail(
                [*keys, "quat_wxyz"],
                fields["quat_wxyz"],
                "quaternion has zero norm; it is not a rotation",
            )
        if abs(norm - 1.0) > _QUAT_NORM_TOL:
            line = rd.line([*keys, "quat_wxyz"])
            at = f" (line {line})" if line else ""
            warnings.warn(
                f"{what}.quat_wxyz{at}: quaternion has norm {norm:.6g}; normalised to unit norm",
                UserWarning,
                stacklevel=4,
            )
        return Rotation.from_quat(np.roll(wxyz / norm, -1))  # scipy wants x, y, z, w
    if required:
        raise rd.fail(
            keys,
            fields,
            "needs an orientation: quat_wxyz [w, x, y, z] or rpy_deg [roll, pitch, yaw]",
        )
    return Rotation.identity()


def _load_path(rd: _Reader, value: object) -> CartesianPath:
    fields = rd.mapping(value, ["path"], ("waypoints",), ())
    wps = fields["waypoints"]
    keys: list[_Key] = ["path", "waypoints"]
    if not isinstance(wps, list):
        raise rd.fail(keys, wps, f"must be a list of waypoints, got {_describe(wps)}")
    if len(wps) < 2:
        raise rd.fail(keys, wps, f"a path needs at least 2 waypoints, got {len(wps)}")
    positions = np.empty((len(wps), 3))
    rotations = []
    for i, wp in enumerate(wps):
        k: list[_Key] = [*keys, i]
        wp = rd.mapping(wp, k, _WAYPOINT_REQUIRED, _WAYPOINT_OPTIONAL)
        positions[i] = rd.numbers(wp["xyz"], [*k, "xyz"], 3, "m", "x, y, z")
        rotations.append(_orientation(rd, wp, k, required=True))
    # CartesianPath numbers waypoints by their index in this list, the same as the file's.
    # Its warnings (repeated waypoints dropped) are held back until it succeeds: when it
    # fails, its error alone says what is wrong.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = CartesianPath(positions, Rotation.concatenate(rotations))
    for w in caught:
        warnings.warn(str(w.message), w.category, stacklevel=3)
    return path


def _check_timing(
    rd: _Reader, path: CartesianPath, speed: float, sample_time: float, output_dt: float
) -> None:
    length = path.length
    ds = speed * sample_time
    if ds > length / 2:
        raise rd.fail(
            ["sample_time"],
            sample_time,
            f"too large: speed x sample_time = {ds:.4g} m, more than half the path length "
            f"({length:.4g} m); the path would have fewer than 3 samples",
        )
    if length / ds > _MAX_SAMPLES:
        raise rd.fail(
            ["sample_time"],
            sample_time,
            f"too small: {length / ds:.3g} path samples (at most {_MAX_SAMPLES:,})",
        )
    path_time = length / speed
    if output_dt > _MAX_OUTPUT_DT:
        raise rd.fail(
            ["output_dt"],
            output_dt,
            f"too large: {output_dt:g} s; a controller period is at most {_MAX_OUTPUT_DT:g} s",
        )
    if output_dt > path_time:
        raise rd.fail(
            ["output_dt"],
            output_dt,
            f"too large: {output_dt:g} s is longer than the whole path takes at full speed "
            f"({path_time:.4g} s)",
        )
    if path_time / output_dt > _MAX_SAMPLES:
        raise rd.fail(
            ["output_dt"],
            output_dt,
            f"too small: at least {path_time / output_dt:.3g} output samples "
            f"(at most {_MAX_SAMPLES:,})",
        )


# ---------------------------------------------------------------------- planning
def plan_scenario(
    scenario: Scenario,
    method: str | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> Plan:
    """Plan a scenario with its method, or with ``method`` (one of :data:`METHODS`).

    Args:
        scenario: from :func:`load_scenario`.
        method: overrides ``scenario.method`` when given.
        progress: optional callback ``progress(stage, fraction_done)``.

    Raises:
        ScenarioError: unknown method.
        IKError: a path sample cannot be reached; its ``waypoint_index`` counts the file's
            waypoints (repeated waypoints included).
        PlanningError: the limits could not all be met.
        SprayPlanError: the baseline methods are not available.
    """
    method = scenario.method if method is None else method
    if method not in METHODS:
        raise ScenarioError(
            "method", method, f"unknown method {method!r}; valid: {', '.join(METHODS)}"
        )
    args = (scenario.robot, scenario.path, scenario.limits)
    if method in (m.value for m in Method):
        from .planner import plan

        settings = dataclasses.replace(scenario.settings, method=Method(method))
        return plan(*args, settings, scenario.seed_q, progress)
    try:
        from . import baselines
    except ImportError as exc:
        raise SprayPlanError(f"method {method} is not available: {exc}") from None
    fn = baselines.plan_linear if method == "linear" else baselines.plan_toppra
    return fn(*args, scenario.settings, seed_q=scenario.seed_q, progress=progress)


# ---------------------------------------------------------------------- output
def _temp_name(target: Path) -> Path:
    return target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def _open_temp(target: Path) -> tuple[int, Path]:
    tmp = _temp_name(target)
    # mode 0o666 lets the umask decide, as for any new file (mkstemp would force 0o600)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
    return fd, tmp


def check_output_path(path: str | os.PathLike[str]) -> Path:
    """Check that ``path`` can be written, before any work is done.

    Returns:
        The path.

    Raises:
        OutputError: the path is a directory, its directory does not exist (or is a file), or
            a file cannot be created there.
    """
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"output path {target} is a directory; give a file name")
    parent = target.parent
    if not parent.is_dir():
        for p in (parent, *parent.parents):
            if p.exists() and not p.is_dir():
                raise OutputError(f"cannot write {target}: {p} is not a directory")
        raise OutputError(f"cannot write {target}: directory {parent} does not exist")
    try:
        fd, tmp = _open_temp(target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror}") from None
    os.close(fd)
    tmp.unlink(missing_ok=True)
    return target


def csv_header(joint_names: Sequence[str]) -> list[str]:
    """Column names of :func:`write_csv` for joints ``joint_names``."""
    cols = ["t", "s", "v", "x", "y", "z"]
    for prefix in ("q", "qd", "qdd"):
        cols += [f"{prefix}_{name}" for name in joint_names]
    return cols


def write_csv(trajectory: Trajectory, path: str | os.PathLike[str]) -> Path:
    """Write the trajectory as CSV, atomically.

    Columns (SI units): ``t`` [s], ``s`` [m], ``v`` [m/s], ``x, y, z`` nominal TCP position
    [m], then ``q_<joint>`` [rad], ``qd_<joint>`` [rad/s] and ``qdd_<joint>`` [rad/s^2] for
    every joint. Numbers are written in the shortest form that reads back to the same float,
    so finite differences of the file's ``q`` give exactly the trajectory's ``qd``/``qdd``.

    Returns:
        The path written.

    Raises:
        OutputError: the file cannot be written; an existing file is then left untouched.
    """
    target = Path(path)
    tr = trajectory
    cols = [tr.t[:, None], tr.s[:, None], tr.v[:, None], tr.position, tr.q, tr.qd, tr.qdd]
    table = np.hstack([np.asarray(c, dtype=float).reshape(len(tr.t), -1) for c in cols])
    header = ",".join(csv_header(tr.joint_names)) + "\n"
    try:
        fd, tmp = _open_temp(target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(header.encode("ascii"))
            for start in range(0, len(table), 4096):
                rows = table[start : start + 4096].tolist()
                f.write("".join(",".join(map(repr, row)) + "\n" for row in rows).encode("ascii"))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
        raise
    _fsync_directory(target.parent)
    return target


def _fsync_directory(directory: Path) -> None:
    """Make the rename durable (POSIX); a no-op where directories cannot be opened."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


_LIMIT_LABELS = {
    "joint_velocity": "joint velocity",
    "joint_acceleration": "joint acceleration",
    "joint_jerk": "joint jerk",
    "speed": "TCP speed",
}


def format_summary(plan: Plan) -> str:
    """The plan's summary figures as a plain-text table (units in the row labels)."""
    sm = plan.summary()
    rows = [
        ("method", sm.method),
        ("desired TCP speed [m/s]", f"{plan.limits.speed:.4g}"),
        ("duration [s]", f"{sm.duration:.3f}"),
        ("path length [m]", f"{sm.length:.3f}"),
        ("path samples", f"{sm.samples}"),
        ("output samples", f"{len(plan.trajectory.t)} every {plan.trajectory.dt * 1e3:g} ms"),
        ("length at >= 95 % speed [%]", f"{100 * sm.fraction_at_speed:.1f}"),
        ("refinements", f"{sm.refinements}"),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"{label:<{width}}  {value}" for label, value in rows]
    lines += ["", f"{'limit':<20}{'worst ratio [-]':>16}  {'holds':<6}joint"]
    order = [k for k in _LIMIT_LABELS if k in sm.worst] + [
        k for k in sm.worst if k not in _LIMIT_LABELS
    ]
    for key in order:
        ratio = sm.worst[key]
        holds = "yes" if ratio <= 1.0 + 1e-6 else "NO"
        joint = sm.worst_joint.get(key) or "-"
        lines.append(f"{_LIMIT_LABELS.get(key, key):<20}{ratio:>16.4f}  {holds:<6}{joint}")
    lines.append("(ratio = peak value / limit on the output samples; <= 1 means it holds)")
    if sm.timings:
        lines += ["", f"{'planning stage':<20}{'time [ms]':>16}"]
        for stage, seconds in sm.timings.items():
            lines.append(f"{stage:<20}{seconds * 1e3:>16.1f}")
        lines.append(f"{'total':<20}{sum(sm.timings.values()) * 1e3:>16.1f}")
    return "\n".join(lines)
