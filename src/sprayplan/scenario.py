"""Scenario files: YAML in, a validated :class:`Scenario` in SI units out.

A scenario file names the robot, the limits and the path (see ``scenarios/`` and the README).
:func:`load_scenario` checks every field and converts it to SI units; each user error raises
a :class:`~sprayplan.errors.SprayPlanError` whose one-line message names the field (dotted, as
``limits.speed`` or ``path.waypoints[3].xyz``, waypoints counted from 0 as in the file's list)
and, where it can, the line of the file. Fixable oddities (a non-unit quaternion, a repeated
waypoint) are corrected with a :class:`UserWarning` instead.

The readers of the fields a scenario shares with a paint job (robot, tool, locked joints,
limits, joint positions, timing) are public here, so that :mod:`sprayplan.painting.job` reads
them the same way. Planning a scenario is :func:`plan_scenario`.

Joint quantities come in two spellings: ``*_deg`` fields in degrees (revolute joints only)
and unit-neutral fields in SI units per joint type, rad (rad/s, ...) for a revolute joint
and m (m/s, ...) for a prismatic one: ``seed_q`` / ``seed_q_deg``, ``home_q`` /
``home_q_deg``, ``limits.joint_acceleration`` / ``joint_acceleration_deg``, the same for
``joint_velocity`` and ``joint_jerk``. Giving both spellings of one is an error, and so is a
``*_deg`` field that covers a prismatic joint (it names the joint): its value would be metres
read as degrees. ``locked_joints: [name, ...]`` removes joints from the robot, held where the
seed (else the home) puts them; the other lists then give one value per moving joint, or
one per joint of the URDF (the locked ones' values are where they are held, and ignored in
the limits).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from .controller import ControllerSettings, read_controller
from .errors import ScenarioError
from .kinematics.drives import MotorModel, read_motor
from .kinematics.path import CartesianPath
from .kinematics.reach import WaypointUnreachable, check_waypoint_distances, check_waypoints
from .kinematics.robot import Robot, urdf_link_names
from .kinematics.robots import BUILTINS
from .planning.limits import Limits
from .planning.methods import METHODS, Progress, method_info, plan_with
from .planning.results import Plan, PlannerSettings
from .yamldoc import Key, Reader, describe, field_name, read_document

__all__ = [
    "Scenario",
    "load_scenario",
    "read_robot",
    "read_robot_and_positions",
    "read_robot_argument",
    "read_limits",
    "read_joint_positions",
    "read_timing",
    "read_orientation",
    "check_timing",
]

_TOP_REQUIRED = ("robot", "limits", "path")
_TOP_OPTIONAL = (
    "tcp_frame",
    "tool",
    "locked_joints",
    "seed_q",
    "seed_q_deg",
    "sample_time",
    "output_dt",
    "method",
    "motor",
    "robot_packages",
    "controller",
)
_LIMITS_REQUIRED = ("speed",)
_LIMITS_OPTIONAL = (
    "joint_acceleration_deg",
    "joint_acceleration",
    "joint_velocity_deg",
    "joint_velocity",
    "joint_jerk_deg",
    "joint_jerk",
)
#: SI units of the unit-neutral joint fields: (revolute, prismatic), by field
_SI_UNITS = {
    "q": ("rad", "m"),
    "joint_velocity": ("rad/s", "m/s"),
    "joint_acceleration": ("rad/s^2", "m/s^2"),
    "joint_jerk": ("rad/s^3", "m/s^3"),
}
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
        robot: the robot, its TCP frame at the gun tip (tool offset applied), the
            ``locked_joints`` removed.
        path: the TCP path through the waypoints.
        limits: TCP speed [m/s] and joint limits [rad/s, rad/s^2, rad/s^3; m/s, ... for
            prismatic joints].
        settings: planner settings (``sample_time``, ``output_dt``).
        seed_q: (n,) IK seed for the first waypoint [rad or m per joint], or ``None`` for the
            robot's home.
        method: the method to plan with, a name of :data:`sprayplan.planning.methods.METHODS`.
        motor: the drives of the ``motor:`` block (for motor-side torques), or ``None``.
        controller: the ``controller:`` section (how a controller program is written), or
            ``None`` without one.
    """

    name: str
    source: Path
    robot: Robot
    path: CartesianPath
    limits: Limits
    settings: PlannerSettings
    seed_q: np.ndarray | None
    method: str = "lookahead"
    motor: MotorModel | None = None
    controller: ControllerSettings | None = None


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
            no such TCP frame, not a serial chain), or cannot follow a path (fewer than six
            moving joints, a ``<mimic>`` joint not locked).
        PathError: the waypoints do not make a path (e.g. all at the same point), or the
            spline through them strays far from the straight lines between them
            (:meth:`CartesianPath.check_polyline_deviation`, which warns below that).

    A waypoint farther from the robot's base than any configuration reaches is refused here
    (``path.waypoints[i].xyz``, e.g. millimetres for metres); whether each waypoint can be
    reached with its orientation is :func:`sprayplan.kinematics.reach.check_waypoints`, at planning.
    """
    source = Path(path)
    data, node = read_document(source)
    rd = Reader(node)
    if not isinstance(data, dict):
        raise rd.fail(
            [],
            data,
            f"the top level of {source} must be a mapping of fields, got {describe(data)}",
        )
    rd.check_duplicate_keys(node, [])
    top = rd.mapping(data, [], _TOP_REQUIRED, _TOP_OPTIONAL)

    robot, (seed_q,) = read_robot_and_positions(rd, top, relative_base(source), ("seed_q",))
    limits = read_limits(rd, top["limits"], robot)
    motor = read_motor(rd, top["motor"], robot) if top.get("motor") is not None else None
    controller = None
    if "controller" in top:
        controller = read_controller(rd, top["controller"], robot.joint_names)
    sample_time, output_dt = read_timing(rd, top)
    method = "lookahead"
    if top.get("method") is not None:
        method = rd.string(top["method"], ["method"], f"one of {', '.join(METHODS)}")
        if method not in METHODS:
            raise rd.fail(
                ["method"], method, f"unknown method {method!r}; valid: {', '.join(METHODS)}"
            )

    cart = _load_path(rd, top["path"])
    _check_distances(rd, top["path"]["waypoints"], robot, cart)
    cart.check_polyline_deviation()
    check_timing(
        rd,
        cart.length,
        limits.speed,
        sample_time,
        output_dt,
        sample_time_set=top.get("sample_time") is not None,
        output_dt_set=top.get("output_dt") is not None,
        path_value=top["path"],
    )
    settings = PlannerSettings(sample_time=sample_time, output_dt=output_dt)
    return Scenario(
        name=source.stem,
        source=source,
        robot=robot,
        path=cart,
        limits=limits,
        settings=settings,
        seed_q=seed_q,
        method=method,
        motor=motor,
        controller=controller,
    )


def read_joint_positions(
    rd: Reader, top: dict[str, Any], key: str, robot: Robot
) -> np.ndarray | None:
    """The joint positions of field ``key`` [rad or m per joint], or ``None`` if not given.

    ``key`` names either spelling (``seed_q`` or ``seed_q_deg``, ``home_q`` or
    ``home_q_deg``): both are read, and giving both is an error. One value per joint of
    ``robot``, or, on a robot with locked joints, per joint of its URDF (the moving joints'
    values are returned).
    """
    return _read_positions(rd, top, key, robot)[0]


def _read_positions(
    rd: Reader, top: dict[str, Any], key: str, robot: Robot
) -> tuple[np.ndarray | None, dict[str, float]]:
    """:func:`read_joint_positions`, and the values the field gives the locked joints."""
    base = key.removesuffix("_deg")
    found = _one_spelling(rd, top, [], base)
    if found is None:
        return None, {}
    field, value = found
    deg = field.endswith("_deg")
    names = _covered(rd, value, [field], robot, deg, "q")
    what = f"joint positions, one per joint of {robot.name}"
    units = [_unit(robot, name, "q", deg) for name in names]
    if not isinstance(value, list):
        unit = "deg" if deg else "rad or m"
        raise rd.fail([field], value, f"must be a list of {what} [{unit}], got {describe(value)}")
    values = np.array(
        [rd.number(x, [field, i], units[i], positive=False) for i, x in enumerate(value)]
    )
    if deg:
        values = np.radians(values)
    by_name = dict(zip(names, values, strict=True))
    locked = {name: float(by_name[name]) for name, _ in robot.locked if name in by_name}
    return np.array([by_name[name] for name in robot.joint_names]), locked


def _one_spelling(
    rd: Reader, block: dict[str, Any], keys: list[Key], base: str
) -> tuple[str, object] | None:
    """``(field, value)`` of ``base`` or ``base_deg`` in ``block``, whichever is given."""
    deg = f"{base}_deg"
    have = [k for k in (base, deg) if block.get(k) is not None]
    if len(have) == 2:
        raise rd.fail(
            [*keys, deg],
            block[deg],
            f"give {base} (SI units: rad or m per joint) or {deg} (degrees), not both",
        )
    return (have[0], block[have[0]]) if have else None


def _covered(
    rd: Reader, value: object, keys: list[Key], robot: Robot, deg: bool, quantity: str
) -> list[str]:
    """The joints a per-joint value gives values for (a scalar: every moving joint).

    A list has one value per moving joint of ``robot`` or, when joints are locked, one per
    joint of its URDF. A ``*_deg`` field that covers a prismatic joint is refused, naming it
    (``quantity``: a key of ``_SI_UNITS``, for the units the message gives).
    """
    moving = list(robot.joint_names)
    names = moving
    if isinstance(value, list):
        every = list(robot.all_joint_names)
        if len(value) == len(every) and robot.locked:
            names = every
        elif len(value) != len(moving):
            n = len(moving)
            also = (
                f" ({n} moving: {len(robot.locked)} locked), or {len(every)}, one per joint of "
                "its URDF"
                if robot.locked
                else ""
            )
            raise rd.fail(
                keys,
                value,
                f"needs one value or {n} values (one per joint of robot {robot.name}, which "
                f"has {n} joints{also}), got {len(value)}",
            )
    if deg:
        full = robot.unlocked or robot
        for name in names:
            if full.prismatic[full.joint_names.index(name)]:
                si = str(keys[-1]).removesuffix("_deg")
                revolute, prismatic = _SI_UNITS[quantity]
                raise rd.fail(
                    keys,
                    value,
                    f"joint {name} of robot {robot.name} is prismatic: its values are in "
                    f"metres, not degrees; give {si} instead, in SI units per joint "
                    f"({revolute} for revolute joints, {prismatic} for prismatic ones)",
                )
    return names


def _unit(robot: Robot, joint: str, quantity: str, deg: bool) -> str:
    """The unit of ``quantity`` (``q`` or a limit field) for ``joint``, as the file gives it."""
    revolute, prismatic = _SI_UNITS[quantity]
    if deg:
        return "deg" + revolute.removeprefix("rad")
    full = robot.unlocked or robot
    return prismatic if full.prismatic[full.joint_names.index(joint)] else revolute


def _read_locked_names(rd: Reader, top: dict[str, Any], robot: Robot) -> list[str]:
    """The ``locked_joints`` list: names of joints of ``robot``, each once."""
    value = top.get("locked_joints")
    if value is None:
        return []
    if not isinstance(value, list):
        raise rd.fail(
            ["locked_joints"], value, f"must be a list of joint names, got {describe(value)}"
        )
    names: list[str] = []
    for i, item in enumerate(value):
        name = rd.string(item, ["locked_joints", i], "a joint name")
        if name not in robot.joint_names:
            raise rd.fail(
                ["locked_joints", i],
                item,
                f"robot {robot.name} has no joint {name!r}; its joints: "
                f"{', '.join(robot.joint_names)}",
            )
        if name in names:
            raise rd.fail(["locked_joints", i], item, f"joint {name} is listed twice")
        names.append(name)
    return names


def read_robot_and_positions(
    rd: Reader, top: dict[str, Any], base: Path, keys: tuple[str, ...]
) -> tuple[Robot, list[np.ndarray | None]]:
    """The robot with its ``locked_joints`` removed, and the joint positions of ``keys``.

    ``keys`` are the position fields to read (``("seed_q",)``, ``("seed_q", "home_q")``),
    each in either spelling (:func:`read_joint_positions`), returned for the moving joints.
    A locked joint is held where the first of them that gives it puts it (a list with one
    value per joint of the URDF), else at the robot's home; two that disagree are an error.

    Raises:
        ScenarioError: a field is wrong (an unknown joint, two positions for a locked one).
        RobotError: the robot cannot be loaded or cannot follow a path
            (:meth:`Robot.check_plannable`: fewer than six moving joints, a mimic joint).
    """
    full = read_robot(rd, top, base)
    names = _read_locked_names(rd, top, full)
    robot = full.lock(names) if names else full
    robot.check_plannable()  # before the lists: "5 joints" says more than "needs 5 values"
    read = [_read_positions(rd, top, key, robot) for key in keys]
    if names:
        held: dict[str, tuple[str, float]] = {}
        for key, (_, locked) in zip(keys, read, strict=True):
            for joint, value in locked.items():
                if joint in held and held[joint][1] != value:
                    other = held[joint][0]
                    raise rd.fail(
                        ["locked_joints"],
                        top["locked_joints"],
                        f"{other} and {key} hold locked joint {joint} at different "
                        f"positions ({held[joint][1]:g} and {value:g} [rad or m])",
                    )
                held.setdefault(joint, (key, value))
        if held:
            q = full.home.copy()
            for joint, (_, value) in held.items():
                q[full.joint_index(joint)] = value
            robot = full.lock(names, q)
    return robot, [positions for positions, _ in read]


def read_limits(rd: Reader, value: object, robot: Robot) -> Limits:
    """The ``limits`` block: TCP speed and joint limits, converted to SI.

    Each joint limit in either spelling: ``joint_acceleration`` (SI per joint type: rad/s^2
    or m/s^2) or ``joint_acceleration_deg`` (deg/s^2, revolute joints only), the same for
    ``joint_velocity`` and ``joint_jerk``; the acceleration is required.
    """
    lim = rd.mapping(value, ["limits"], _LIMITS_REQUIRED, _LIMITS_OPTIONAL)
    speed = rd.number(lim["speed"], ["limits", "speed"], "m/s")
    acc = _read_joint_limit(rd, lim, "joint_acceleration", robot)
    if acc is None:
        raise rd.fail(
            ["limits", "joint_acceleration_deg"],
            None,
            "required field is missing (or give joint_acceleration, in SI units per joint: "
            "rad/s^2 or m/s^2)",
        )
    vel = _read_joint_limit(rd, lim, "joint_velocity", robot)
    jerk = _read_joint_limit(rd, lim, "joint_jerk", robot)
    return Limits.for_robot(robot, speed, acc, vel, jerk)


def _read_joint_limit(
    rd: Reader, lim: dict[str, Any], name: str, robot: Robot
) -> float | np.ndarray | None:
    """Limit ``name`` of the limits block in SI units (a scalar or (n,)), or ``None``."""
    found = _one_spelling(rd, lim, ["limits"], name)
    if found is None:
        return None
    field, value = found
    keys: list[Key] = ["limits", field]
    deg = field.endswith("_deg")
    names = _covered(rd, value, keys, robot, deg, name)
    if isinstance(value, list):
        values = np.array(
            [
                rd.number(x, [*keys, i], _unit(robot, names[i], name, deg))
                for i, x in enumerate(value)
            ]
        )
        values = np.array([v for v, j in zip(values, names, strict=True) if j in robot.joint_names])
    else:
        unit = _unit(robot, robot.joint_names[0], name, deg) if deg else "SI per joint"
        values = rd.number(value, keys, unit)
    return np.radians(values) if deg else values


def read_timing(rd: Reader, top: dict[str, Any]) -> tuple[float, float]:
    """``(sample_time, output_dt)`` [s], 4 ms each unless the file says otherwise."""
    sample_time = output_dt = 0.004
    if top.get("sample_time") is not None:
        sample_time = rd.number(top["sample_time"], ["sample_time"], "s")
    if top.get("output_dt") is not None:
        output_dt = rd.number(top["output_dt"], ["output_dt"], "s")
    return sample_time, output_dt


def read_robot_argument(name: str, tcp_frame: str | None = None) -> Robot:
    """A robot named on the command line: a built-in name or a URDF path (with its frame)."""
    top: dict[str, Any] = {"robot": name}
    if tcp_frame is not None:
        top["tcp_frame"] = tcp_frame
    fields = {"robot": "--robot", "tcp_frame": "--tcp-frame"}
    try:
        return read_robot(Reader(None), top, Path.cwd())
    except ScenarioError as exc:
        raise ScenarioError(fields.get(exc.field, exc.field), exc.value, exc.reason) from None


def relative_base(source: Path) -> Path:
    """The folder a document's relative paths (its URDF) are read against.

    The document's own folder; the current directory for a stream (``/dev/stdin``, a pipe,
    a ``/proc/<pid>/fd/`` entry), whose resolved "folder" is no place a user wrote a path for.
    """
    source = Path(source)
    resolved = source.resolve()
    stream = source.parts[:2] == ("/", "dev") or resolved.parts[:2] == ("/", "proc")
    if stream or not resolved.is_file():
        return Path.cwd()
    return resolved.parent


def read_robot(rd: Reader, top: dict[str, Any], base: Path) -> Robot:
    """The robot of fields ``robot``, ``tcp_frame`` and ``tool``; URDFs relative to ``base``."""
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
        rot = read_orientation(rd, tool_fields, ["tool"], required=False)
        tool = pin.SE3(rot.as_matrix(), xyz)
    packages = read_robot_packages(rd, top, base)
    if name in BUILTINS:
        return Robot.builtin(name, tcp_frame, tool)
    urdf = base / Path(name).expanduser()  # an absolute path stays as it is
    looks_like_file = (
        name.lower().endswith((".urdf", ".xml")) or "/" in name or "\\" in name or urdf.exists()
    )
    if not looks_like_file:
        return Robot.builtin(name)  # raises RobotError listing the built-in names
    if urdf.is_file():
        links = urdf_link_names(urdf)
        if tcp_frame is None:
            raise rd.fail(
                ["tcp_frame"],
                None,
                "required when the robot is a URDF file (the frame the "
                f"gun is mounted on); links in {urdf.name}: {', '.join(links)}",
            )
    # a missing or unreadable file: Robot.from_urdf says so before it looks for the frame
    return Robot.from_urdf(urdf, tcp_frame or "", tool, package_dirs=packages)


def read_robot_packages(rd: Reader, top: dict[str, Any], base: Path) -> tuple[str, ...]:
    """The ``robot_packages`` list: folders (relative to ``base``) of ``package://`` meshes.

    Each folder holds ROS packages (``NAME/`` for ``package://NAME/...``) or is one; they are
    looked up before ``ROS_PACKAGE_PATH`` and the installed packages.
    """
    value = top.get("robot_packages")
    if value is None:
        return ()
    if not isinstance(value, list):
        raise rd.fail(
            ["robot_packages"], value, f"must be a list of folders, got {describe(value)}"
        )
    out = []
    for i, item in enumerate(value):
        folder = base / Path(rd.string(item, ["robot_packages", i], "a folder")).expanduser()
        if not folder.is_dir():
            what = "is a file, not a folder" if folder.exists() else "does not exist"
            raise rd.fail(["robot_packages", i], item, f"{folder} {what}")
        out.append(str(folder.resolve()))
    return tuple(out)


def read_orientation(
    rd: Reader, fields: dict[str, Any], keys: list[Key], *, required: bool
) -> Rotation:
    """The orientation of a mapping with ``quat_wxyz`` or ``rpy_deg`` (identity if neither)."""
    has_quat = fields.get("quat_wxyz") is not None
    has_rpy = fields.get("rpy_deg") is not None
    what = field_name(keys)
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


def _load_path(rd: Reader, value: object) -> CartesianPath:
    fields = rd.mapping(value, ["path"], ("waypoints",), ())
    wps = fields["waypoints"]
    keys: list[Key] = ["path", "waypoints"]
    if not isinstance(wps, list):
        raise rd.fail(keys, wps, f"must be a list of waypoints, got {describe(wps)}")
    if len(wps) < 2:
        raise rd.fail(keys, wps, f"a path needs at least 2 waypoints, got {len(wps)}")
    positions = np.empty((len(wps), 3))
    rotations = []
    for i, wp in enumerate(wps):
        k: list[Key] = [*keys, i]
        wp = rd.mapping(wp, k, _WAYPOINT_REQUIRED, _WAYPOINT_OPTIONAL)
        positions[i] = rd.numbers(wp["xyz"], [*k, "xyz"], 3, "m", "x, y, z")
        rotations.append(read_orientation(rd, wp, k, required=True))
    # CartesianPath numbers waypoints by their index in this list, the same as the file's.
    # Its warnings (repeated waypoints dropped) are held back until it succeeds: when it
    # fails, its error alone says what is wrong.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = CartesianPath(positions, Rotation.concatenate(rotations))
    for w in caught:
        warnings.warn(str(w.message), w.category, stacklevel=3)
    return path


def _check_distances(rd: Reader, waypoints: list, robot: Robot, path: CartesianPath) -> None:
    """Refuse a waypoint beyond the robot's reach, naming its ``xyz`` field and line."""
    try:
        check_waypoint_distances(robot, path.positions, path.waypoint_indices)
    except WaypointUnreachable as exc:
        i = exc.waypoint_index
        keys: list[Key] = ["path", "waypoints", i, "xyz"]
        raise rd.fail(keys, waypoints[i]["xyz"], f"waypoint {i} {exc.reason}") from None


def check_timing(
    rd: Reader,
    length: float,
    speed: float,
    sample_time: float,
    output_dt: float,
    *,
    sample_time_set: bool = True,
    output_dt_set: bool = True,
    path_value: object = None,
) -> None:
    """Refuse a ``sample_time`` or ``output_dt`` that makes too few or too many samples.

    A field is blamed only when the file sets it (``*_set``). A default that does not fit
    the path is no error where the planner adapts: a path shorter than a few steps of the
    default ``sample_time`` is sampled in shorter steps (as :func:`sprayplan.plan` does),
    and a path that takes less than the default ``output_dt`` still gets its start and
    stop ramps. A path too long for the defaults is refused as the path (field ``path``,
    value ``path_value``), with the field to set.
    """
    ds = speed * sample_time
    path_time = length / speed
    if ds > length / 2 and sample_time_set:
        raise rd.fail(
            ["sample_time"],
            sample_time,
            f"too large: speed x sample_time = {ds:.4g} m, more than half the path length "
            f"({length:.4g} m); the path would have fewer than 3 samples",
        )
    if length / ds > _MAX_SAMPLES:
        if not sample_time_set:
            raise rd.fail(
                ["path"],
                path_value,
                f"too long: {length:.4g} m at {speed:g} m/s makes {length / ds:.3g} path "
                f"samples at the default sample_time ({sample_time:g} s), at most "
                f"{_MAX_SAMPLES:,}; set a longer sample_time or split the path",
            )
        raise rd.fail(
            ["sample_time"],
            sample_time,
            f"too small: {length / ds:.3g} path samples (at most {_MAX_SAMPLES:,})",
        )
    if output_dt > _MAX_OUTPUT_DT:
        raise rd.fail(
            ["output_dt"],
            output_dt,
            f"too large: {output_dt:g} s; a controller period is at most {_MAX_OUTPUT_DT:g} s",
        )
    if output_dt > path_time and output_dt_set:
        raise rd.fail(
            ["output_dt"],
            output_dt,
            f"too large: {output_dt:g} s is longer than the whole path takes at full speed "
            f"({path_time:.4g} s)",
        )
    if path_time / output_dt > _MAX_SAMPLES:
        if not output_dt_set:
            raise rd.fail(
                ["path"],
                path_value,
                f"too long: {length:.4g} m at {speed:g} m/s takes at least "
                f"{path_time / output_dt:.3g} output samples at the default output_dt "
                f"({output_dt:g} s), at most {_MAX_SAMPLES:,}; set a longer output_dt or "
                "split the path",
            )
        raise rd.fail(
            ["output_dt"],
            output_dt,
            f"too small: at least {path_time / output_dt:.3g} output samples "
            f"(at most {_MAX_SAMPLES:,})",
        )


def plan_scenario(
    scenario: Scenario,
    method: str | None = None,
    progress: Progress | None = None,
) -> Plan:
    """Plan a scenario with its method, or with ``method`` (one of :data:`METHODS`).

    Args:
        scenario: from :func:`sprayplan.scenario.load_scenario`.
        method: overrides ``scenario.method`` when given.
        progress: optional callback ``progress(stage, fraction_done)``.

    Raises:
        ScenarioError: unknown method.
        IKError: a waypoint cannot be reached by itself (``WaypointUnreachable``, naming
            it) or a path sample cannot be reached; its ``waypoint_index`` counts the file's
            waypoints from 0 (repeated waypoints included).
        PlanningError: the limits could not all be met.
    """
    name = scenario.method if method is None else method
    method_info(name)  # an unknown method is the first thing to say
    # each waypoint by itself first: an unreachable one is named, not a sample near it
    check_waypoints(scenario.robot, scenario.path, scenario.seed_q, scenario.settings.ik)
    return plan_with(
        name,
        scenario.robot,
        scenario.path,
        scenario.limits,
        scenario.settings,
        scenario.seed_q,
        progress,
    )
