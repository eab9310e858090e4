"""Robot: a pinocchio model, the TCP frame, joint limits and inertias.

A :class:`Robot` is built from any URDF (:meth:`Robot.from_urdf`), from a table of
Denavit-Hartenberg parameters (:meth:`Robot.from_dh`) or from a built-in description
(:meth:`Robot.builtin`, see :mod:`sprayplan.kinematics.robots`). Kinematics and dynamics are
pinocchio's; this class only adds the TCP frame (the spray-gun tip) and the limits the planner
needs.

Conventions: joint positions ``q`` in rad (m for prismatic joints), shape ``(n_joints,)``;
poses as :class:`pinocchio.SE3` in the robot base frame; Jacobians are 6 x n, expressed at the
TCP origin in base-frame axes (``LOCAL_WORLD_ALIGNED``), linear rows first. A robot may have
more than six joints (a 7-axis arm, an arm on a rail; the IK resolves the redundancy); joints
that must not move are locked (:meth:`Robot.lock`), which removes them from the model. The
URDF loader reports what it cannot use in one line naming it (a xacro file, a ``<limit>``
without velocity, a frame name shared by a link and a joint at different places) and keeps
the URDF parser's own messages off the terminal; ``<mimic>`` joints are kept as
:class:`MimicJoint` and must be locked together with the joint they follow.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotError
from .robots import builtin_entry, urdf_path

__all__ = ["MimicJoint", "Robot", "SerialChain", "TCP_FRAME_NAME", "MIN_JOINTS", "reach_bound"]

#: Name of the frame sprayplan adds at the tool tip (tcp_frame composed with the tool offset).
TCP_FRAME_NAME = "sprayplan_tcp"

_ONE_DOF_JOINTS = ("JointModelR", "JointModelP")  # revolute and prismatic, any axis

#: Joints a robot needs to follow a spray path: the gun's position and orientation are set.
MIN_JOINTS = 6

_XACRO_NS = "http://www.ros.org/wiki/xacro"


#: Joint kinds of :class:`SerialChain`, by pinocchio joint model name.
JOINT_KINDS = {
    "JointModelRX": 0,
    "JointModelRY": 1,
    "JointModelRZ": 2,
    "JointModelRevoluteUnaligned": 3,
    "JointModelPX": 4,
    "JointModelPY": 5,
    "JointModelPZ": 6,
    "JointModelPrismaticUnaligned": 7,
}


def _readonly(a: np.ndarray, dtype: type = float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class SerialChain:
    """A robot's kinematic chain as plain arrays, for compiled kinematics (:mod:`.ik_kernel`).

    Joint ``i`` sits at ``placement[i]`` in the frame of joint ``i - 1`` (of the base for
    ``i = 0``) and turns about, or slides along, ``axis[i]`` of its own frame. The arrays are
    pinocchio's, unchanged (``model.jointPlacements``, the joint models' axes and the TCP
    frame's placement), so the kernel can repeat pinocchio's arithmetic.

    Attributes:
        rotation: (n, 3, 3) rotation of each joint's placement.
        translation: (n, 3) translation of each joint's placement [m].
        kind: (n,) joint kind, a value of :data:`JOINT_KINDS` (0-2 revolute about x, y, z;
            3 revolute about ``axis``; 4-6 prismatic along x, y, z; 7 prismatic along ``axis``).
        axis: (n, 3) unit joint axis in the joint's frame.
        tcp_rotation: (3, 3) rotation of the TCP frame in the frame of its joint.
        tcp_translation: (3,) translation of the TCP frame in the frame of its joint [m].
        tcp_joints: how many joints, from the base, move the TCP (the TCP's joint is the last).
    """

    rotation: np.ndarray
    translation: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    tcp_rotation: np.ndarray
    tcp_translation: np.ndarray
    tcp_joints: int

    @classmethod
    def from_model(cls, model: pin.Model, frame_id: int) -> SerialChain | None:
        """The chain from the base to frame ``frame_id``.

        ``None`` if it is not one that :class:`SerialChain` describes (a joint of another
        type, a branch).
        """
        n = model.njoints - 1
        kind = np.empty(n, dtype=np.int64)
        axis = np.zeros((n, 3))
        for j in range(1, model.njoints):
            joint = model.joints[j]
            code = JOINT_KINDS.get(joint.shortname())
            if code is None or model.parents[j] != j - 1 or joint.idx_q != j - 1:
                return None
            kind[j - 1] = code
            if code in (3, 7):
                axis[j - 1] = joint.extract().axis
            else:
                axis[j - 1, code % 4] = 1.0
        placements = [model.jointPlacements[j] for j in range(1, model.njoints)]
        frame = model.frames[frame_id]
        return cls(
            rotation=_readonly([M.rotation for M in placements]),
            translation=_readonly([M.translation for M in placements]),
            kind=_readonly(kind, np.int64),
            axis=_readonly(axis),
            tcp_rotation=_readonly(frame.placement.rotation),
            tcp_translation=_readonly(frame.placement.translation),
            tcp_joints=int(frame.parentJoint),
        )


@dataclass(frozen=True)
class MimicJoint:
    """A URDF ``<mimic>`` joint: ``q[joint] = multiplier * q[leader] + offset``.

    sprayplan does not model the coupling as a joint of its own: a mimic joint must be
    locked (:meth:`Robot.lock`) together with its leader, and is then locked where the rule
    puts it.
    """

    joint: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial robot with a TCP frame, ready for the planner.

    Attributes:
        name: a label (the built-in name or the URDF file stem).
        model: the pinocchio model; it holds an extra frame :data:`TCP_FRAME_NAME`.
        tcp_frame_id: index of that frame in ``model.frames``.
        joint_names: URDF names of the actuated joints, base to tip.
        q_lower: (n,) lower joint position limits [rad or m].
        q_upper: (n,) upper joint position limits [rad or m].
        qd_max: (n,) joint velocity limits [rad/s or m/s]; ``inf`` where the model has none.
        home: (n,) default configuration, the IK seed when none is given [rad or m].
        source: the URDF path, or a short description.
        locked: the joints removed by :meth:`lock`, with the position each is held at
            [rad or m], in the order of the URDF.
        unlocked: the robot before :meth:`lock`, every joint moving (``None`` when nothing
            is locked).
        mimic: the URDF's ``<mimic>`` joints that are still in the model (each makes
            :meth:`check_plannable` fail).
        package_dirs: folders where the URDF's ``package://`` meshes are looked up first
            (a job's ``robot_packages``; see :func:`sprayplan.cell.mesh_search_dirs`).
    """

    name: str
    model: pin.Model
    tcp_frame_id: int
    joint_names: tuple[str, ...]
    q_lower: np.ndarray
    q_upper: np.ndarray
    qd_max: np.ndarray
    home: np.ndarray
    source: str = ""
    locked: tuple[tuple[str, float], ...] = ()
    unlocked: Robot | None = field(default=None, repr=False)
    mimic: tuple[MimicJoint, ...] = ()
    package_dirs: tuple[str, ...] = ()
    _data: pin.Data = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # scratch space of this object's own kinematics methods only; every other user (IK,
        # dynamics, views) makes its own with new_data(), so none sees another's state
        object.__setattr__(self, "_data", self.model.createData())
        for name in ("q_lower", "q_upper", "qd_max", "home"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        n = self.n_joints
        for name in ("q_lower", "q_upper", "qd_max", "home"):
            if getattr(self, name).shape != (n,):
                raise RobotError(f"robot {self.name}: {name} must have {n} values")

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        tcp_frame: str,
        tool: pin.SE3 | None = None,
        *,
        home: Sequence[float] | None = None,
        velocity_limits: Sequence[float] | None = None,
        name: str | None = None,
        locked_joints: Mapping[str, float] | Sequence[str] | None = None,
        package_dirs: Sequence[str | Path] = (),
    ) -> Robot:
        """Load a serial robot from a URDF file.

        Args:
            path: URDF file.
            tcp_frame: name of the URDF frame (link or joint) the tool is attached to.
            tool: fixed transform from ``tcp_frame`` to the gun tip; identity if ``None``.
            home: default configuration [rad or m per joint]; the middle of the joint range
                if ``None`` (0 where the range is symmetric).
            velocity_limits: (n,) joint velocity limits [rad/s or m/s]; the URDF's if
                ``None``.
            name: label of the robot; the file stem if ``None``.
            locked_joints: joints to remove from the model (:meth:`lock`): names (locked at
                ``home``) or a mapping of name to position [rad or m].
            package_dirs: folders where the URDF's ``package://`` meshes are looked up first
                (:attr:`package_dirs`).

        Raises:
            RobotError: the file is missing, a directory, unreadable, a xacro file or not
                URDF that the parser accepts (a ``<limit>`` without velocity, ...; the message
                names the joint), the frame does not exist (the message lists the frames) or names a
                link and a joint at different places, or the model is not a serial chain of
                revolute or prismatic joints.
        """
        path = Path(path)
        if path.is_dir():
            raise RobotError(f"URDF path {path} is a directory, not a file")
        if not path.is_file():
            raise RobotError(f"URDF file not found: {path}")
        mimic = _check_urdf_text(path)
        try:
            with _quiet_stderr() as chatter:
                model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            first = _first_error(chatter.text()) or _first_line(exc)
            raise RobotError(f"cannot read URDF {path}: {first}") from None
        robot = cls._from_model(
            model,
            tcp_frame,
            tool,
            home=home,
            velocity_limits=velocity_limits,
            name=name or path.stem,
            source=str(path),
            mimic=mimic,
            package_dirs=tuple(str(d) for d in package_dirs),
        )
        if locked_joints is None or len(locked_joints) == 0:
            return robot
        if isinstance(locked_joints, Mapping):
            q = robot.home.copy()
            for joint, value in locked_joints.items():
                q[robot.joint_index(joint)] = float(value)
            return robot.lock(list(locked_joints), q)
        return robot.lock(list(locked_joints))

    @classmethod
    def from_dh(
        cls,
        dh: Sequence[Sequence[float]],
        *,
        q_lower: Sequence[float] | None = None,
        q_upper: Sequence[float] | None = None,
        velocity_limits: Sequence[float] | None = None,
        masses: Sequence[float] | None = None,
        tool: pin.SE3 | None = None,
        name: str = "dh_robot",
    ) -> Robot:
        """Build an all-revolute robot from standard Denavit-Hartenberg rows.

        Each row is ``(a [m], alpha [rad], d [m], theta_offset [rad])``; the transform of row
        ``i`` is ``Rz(q_i + theta_offset) Tz(d) Tx(a) Rx(alpha)``. Each link gets a point mass
        (default 1 kg) at the middle of its ``a``/``d`` offsets, enough for inverse dynamics to
        run; pass real inertias through a URDF when torques matter.
        """
        rows = np.asarray(dh, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != 4 or len(rows) == 0:
            raise RobotError("a DH table needs rows of (a, alpha, d, theta_offset)")
        n = len(rows)
        masses = np.ones(n) if masses is None else np.asarray(masses, dtype=float)
        model = pin.Model()
        model.name = name
        parent = 0
        parent_frame = 0
        placement = pin.SE3.Identity()
        for i, (a, alpha, d, offset) in enumerate(rows):
            jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
            joint_frame = model.addJointFrame(jid, parent_frame)
            after = _dh_transform(a, alpha, d, offset)
            com = 0.5 * after.translation
            model.appendBodyToJoint(
                jid, pin.Inertia.FromSphere(float(masses[i]), 0.05), pin.SE3(np.eye(3), com)
            )
            parent_frame = model.addBodyFrame(f"link{i + 1}", jid, pin.SE3.Identity(), joint_frame)
            parent, placement = jid, after
        model.addFrame(pin.Frame("flange", parent, parent_frame, placement, pin.FrameType.OP_FRAME))
        model.lowerPositionLimit = np.full(n, -np.pi) if q_lower is None else np.asarray(q_lower)
        model.upperPositionLimit = np.full(n, np.pi) if q_upper is None else np.asarray(q_upper)
        model.velocityLimit = (
            np.full(n, np.inf) if velocity_limits is None else np.asarray(velocity_limits)
        )
        return cls._from_model(model, "flange", tool, name=name, source="DH table")

    @classmethod
    def builtin(cls, name: str, tcp_frame: str | None = None, tool: pin.SE3 | None = None) -> Robot:
        """A built-in robot by name; see :func:`sprayplan.kinematics.robots.builtin_names`.

        Args:
            name: the built-in's name.
            tcp_frame: frame the tool is attached to; the built-in's gun tip if ``None``.
            tool: optional fixed transform from ``tcp_frame`` to the tool tip.
        """
        entry = builtin_entry(name)
        return cls.from_urdf(
            urdf_path(name),
            tcp_frame or entry.tcp_frame,
            tool,
            home=np.asarray(entry.home, dtype=float),
            name=name,
        )

    @classmethod
    def _from_model(
        cls,
        model: pin.Model,
        tcp_frame: str,
        tool: pin.SE3 | None,
        *,
        home: Sequence[float] | None = None,
        velocity_limits: Sequence[float] | None = None,
        name: str,
        source: str,
        mimic: Sequence[MimicJoint] = (),
        package_dirs: tuple[str, ...] = (),
    ) -> Robot:
        _check_serial_chain(model, name)
        parent_frame = _frame_id(model, tcp_frame, name)
        parent = model.frames[parent_frame]
        tool = pin.SE3.Identity() if tool is None else tool
        tcp = pin.Frame(
            TCP_FRAME_NAME,
            parent.parentJoint,
            parent_frame,
            parent.placement * tool,
            pin.FrameType.OP_FRAME,
        )
        tcp_id = model.addFrame(tcp, False)
        lower = np.array(model.lowerPositionLimit, dtype=float)
        upper = np.array(model.upperPositionLimit, dtype=float)
        if velocity_limits is None:
            qd = np.array(model.velocityLimit, dtype=float)
            qd[qd <= 0] = np.inf  # URDFs without <limit velocity> give 0
        else:
            qd = np.asarray(velocity_limits, dtype=float)
        if home is None:
            mid = 0.5 * (lower + upper)
            home_q = np.where(np.isfinite(mid), mid, 0.0)
        else:
            home_q = np.asarray(home, dtype=float)
        names = tuple(model.names[j] for j in range(1, model.njoints))
        return cls(
            name=name,
            model=model,
            tcp_frame_id=tcp_id,
            joint_names=names,
            q_lower=lower,
            q_upper=upper,
            qd_max=qd,
            home=home_q,
            source=source,
            mimic=tuple(mimic),
            package_dirs=package_dirs,
        )

    # ------------------------------------------------------------------ locking
    def joint_index(self, joint: str) -> int:
        """Index of ``joint`` in :attr:`joint_names`; a :class:`RobotError` listing them if none."""
        try:
            return self.joint_names.index(joint)
        except ValueError:
            locked = dict(self.locked)
            why = " (it is locked)" if joint in locked else ""
            raise RobotError(
                f"robot {self.name} has no moving joint '{joint}'{why}; its joints: "
                f"{', '.join(self.joint_names)}"
            ) from None

    def lock(self, joints: Sequence[str], q: Sequence[float] | None = None) -> Robot:
        """This robot with ``joints`` held still: removed from the model.

        The model is pinocchio's ``buildReducedModel`` at ``q``: the locked joints' motion at
        their positions in ``q`` becomes part of the fixed placements, so the new robot's
        joints, limits, home and trajectories are the remaining joints only, in order. A
        ``<mimic>`` joint is locked where its rule puts it, from its leader's position, and
        only together with its leader.

        Args:
            joints: names of joints of this robot.
            q: (n,) positions of every joint of this robot [rad or m], of which those of
                ``joints`` are used; :attr:`home` if ``None``.

        Raises:
            RobotError: an unknown or repeated joint (the message lists the joints), a mimic
                joint locked without its leader or the other way round, or every joint
                locked.
        """
        names = list(joints)
        q_all = self.home.copy() if q is None else np.array(q, dtype=float)
        if q_all.shape != (self.n_joints,):
            raise RobotError(
                f"robot {self.name}: locking needs {self.n_joints} joint positions, "
                f"got {q_all.size}"
            )
        idx = [self.joint_index(joint) for joint in names]
        repeated = sorted({j for j in names if names.count(j) > 1})
        if repeated:
            raise RobotError(f"robot {self.name}: joint '{repeated[0]}' is locked twice")
        if not idx:
            return self
        if len(idx) == self.n_joints:
            raise RobotError(f"robot {self.name}: every joint is locked; nothing would move")
        locked_set = set(names)
        mimic = []
        for m in self.mimic:
            if (m.joint in locked_set) != (m.leader in locked_set):
                raise RobotError(_mimic_message(self.name, m, "lock both or neither"))
            if m.joint in locked_set:  # the rule, not the given position
                q_all[self.joint_index(m.joint)] = (
                    m.multiplier * q_all[self.joint_index(m.leader)] + m.offset
                )
            else:
                mimic.append(m)
        reduced = _reduced_model(self.model, [self.model.getJointId(j) for j in names], q_all)
        keep = [i for i in range(self.n_joints) if i not in set(idx)]
        held = dict(self.locked)
        held.update({j: float(q_all[i]) for j, i in zip(names, idx, strict=True)})
        order = [j for j in self.all_joint_names if j in held]
        return Robot(
            name=self.name,
            model=reduced,
            tcp_frame_id=reduced.getFrameId(TCP_FRAME_NAME),
            joint_names=tuple(self.joint_names[i] for i in keep),
            q_lower=self.q_lower[keep],
            q_upper=self.q_upper[keep],
            qd_max=self.qd_max[keep],
            home=self.home[keep],
            source=self.source,
            locked=tuple((j, held[j]) for j in order),
            unlocked=self.unlocked or self,
            mimic=tuple(mimic),
            package_dirs=self.package_dirs,
        )

    def check_plannable(self) -> None:
        """Raise a :class:`RobotError` if the planner cannot move this robot along a path.

        A spray path sets the gun's position and orientation, six degrees of freedom: the
        robot needs at least :data:`MIN_JOINTS` moving joints (more are resolved by the IK's
        null space). A ``<mimic>`` joint left in the model would move on its own, against
        its rule: it must be locked with its leader (:meth:`lock`).
        """
        if self.mimic:
            raise RobotError(
                _mimic_message(
                    self.name,
                    self.mimic[0],
                    "lock it with the joint it follows (locked_joints: "
                    f"[{self.mimic[0].leader}, {self.mimic[0].joint}]) or remove the <mimic>",
                )
            )
        if self.n_joints < MIN_JOINTS:
            locked = f"; {', '.join(j for j, _ in self.locked)} locked" if self.locked else ""
            raise RobotError(
                f"robot {self.name} has {self.n_joints} moving joints "
                f"({', '.join(self.joint_names)}{locked}): a spray path sets the gun's "
                f"position and orientation, which needs at least {MIN_JOINTS} joints"
            )

    @property
    def all_joint_names(self) -> tuple[str, ...]:
        """Every actuated joint of the URDF, locked ones included, base to tip."""
        return self.joint_names if self.unlocked is None else self.unlocked.joint_names

    @functools.cached_property
    def prismatic(self) -> np.ndarray:
        """(n,) boolean mask of the prismatic joints (positions in m, the others in rad)."""
        kinds = [self.model.joints[j].shortname() for j in range(1, self.model.njoints)]
        return _readonly([k.startswith("JointModelP") for k in kinds], bool)

    # ------------------------------------------------------------------ kinematics
    def new_data(self) -> pin.Data:
        """A fresh pinocchio ``Data`` for this robot's model (one per user of the model)."""
        return self.model.createData()

    @property
    def n_joints(self) -> int:
        """Number of actuated joints."""
        return self.model.nq

    def fk(self, q: np.ndarray) -> pin.SE3:
        """Pose of the TCP in the base frame for joint positions ``q`` (n,) [rad]."""
        pin.framesForwardKinematics(self.model, self._data, np.asarray(q, dtype=float))
        return self._data.oMf[self.tcp_frame_id].copy()

    def fk_positions(self, q: np.ndarray) -> np.ndarray:
        """TCP positions for many configurations: ``q`` (m, n) [rad] -> (m, 3) [m]."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.empty((len(q), 3))
        model, data, fid = self.model, self._data, self.tcp_frame_id
        for k, qk in enumerate(q):
            pin.forwardKinematics(model, data, qk)
            out[k] = pin.updateFramePlacement(model, data, fid).translation
        return out

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """TCP Jacobian (6, n) at ``q``: ``[v; w] = J qd``, base-frame axes, at the TCP origin."""
        q = np.asarray(q, dtype=float)
        return pin.computeFrameJacobian(
            self.model, self._data, q, self.tcp_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).copy()

    def joint_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axis lines of every joint at ``q``: unit directions (n, 3) and points on them (n, 3).

        Taken from the spatial Jacobian (a pure rotation ``w`` about a line through ``p`` has
        linear part ``v = -w x p``, so ``p = w x v``), which works for any joint axis.
        """
        J = pin.computeJointJacobians(self.model, self._data, np.asarray(q, dtype=float))
        v, w = J[:3].T, J[3:].T
        dirs = w / np.linalg.norm(w, axis=1, keepdims=True)
        points = np.cross(dirs, v)
        return dirs, points

    @functools.cached_property
    def serial_chain(self) -> SerialChain | None:
        """The chain from the base to the TCP as arrays, for the IK's compiled kernel.

        A :class:`SerialChain`, or ``None`` for a model it cannot describe.
        """
        return SerialChain.from_model(self.model, self.tcp_frame_id)

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Boolean (n,) mask: which joints of ``q`` are within their position limits."""
        q = np.asarray(q, dtype=float)
        return (q >= self.q_lower - tol) & (q <= self.q_upper + tol)

    def arm_mass(self) -> float:
        """Sum of the masses of the moving links [kg] (the fixed base is not counted)."""
        return float(sum(inertia.mass for inertia in self.model.inertias[1:]))


def _dh_transform(a: float, alpha: float, d: float, theta: float) -> pin.SE3:
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    R = np.array([[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]])
    return pin.SE3(R, np.array([a * ct, a * st, d]))


def _check_serial_chain(model: pin.Model, name: str) -> None:
    if model.njoints < 2:
        raise RobotError(f"robot {name} has no actuated joint")
    for j in range(1, model.njoints):
        joint = model.joints[j]
        short = joint.shortname()
        if joint.nq != 1 or joint.nv != 1 or not short.startswith(_ONE_DOF_JOINTS):
            raise RobotError(
                f"robot {name} is not a serial chain of revolute/prismatic joints: joint "
                f"'{model.names[j]}' is {short} (continuous, floating and multi-DOF joints "
                "are not supported)"
            )
        if model.parents[j] != j - 1:
            raise RobotError(
                f"robot {name} is not a serial chain: joint '{model.names[j]}' branches from "
                f"'{model.names[model.parents[j]]}'"
            )


def urdf_link_names(urdf: Path) -> list[str]:
    """Link names of a URDF; a file that is not URDF at all is reported here, in one line.

    (The URDF parser under pinocchio prints its own diagnosis to stderr, past Python.)
    """
    try:
        root = _urdf_root(urdf)
    except OSError:
        return []  # Robot.from_urdf reports it
    links = [str(e.get("name")) for e in root.iter("link")]
    if not links:
        raise RobotError(f"cannot read URDF {urdf}: it has no <link> element")
    return links


def _reduced_model(model: pin.Model, joint_ids: list[int], q: np.ndarray) -> pin.Model:
    """``pinocchio.buildReducedModel``, for models whose frame names repeat, too.

    (It looks frames up by name, which fails for a name a link and a joint share: those get
    unique names for the call and their own back after it.)
    """
    names = [f.name for f in model.frames]
    repeated = {n for n in names if names.count(n) > 1}
    if not repeated:
        return pin.buildReducedModel(model, joint_ids, q)
    work = model.copy()
    renamed = {}
    for i, frame in enumerate(work.frames):
        if frame.name in repeated:
            tmp = f"{frame.name}#sprayplan{i}"
            renamed[tmp] = frame.name
            frame.name = tmp
            work.frames[i] = frame
    reduced = pin.buildReducedModel(work, joint_ids, q)
    for i, frame in enumerate(reduced.frames):
        if frame.name in renamed:
            frame.name = renamed[frame.name]
            reduced.frames[i] = frame
    return reduced


def _mimic_message(robot: str, m: MimicJoint, fix: str) -> str:
    return (
        f"robot {robot}: joint '{m.joint}' mimics '{m.leader}' (a URDF <mimic>: "
        f"{m.multiplier:g} x {m.leader} + {m.offset:g}), which sprayplan does not model as a "
        f"joint; {fix}"
    )


def _frame_id(model: pin.Model, frame: str, robot: str) -> int:
    """The id of frame ``frame``; one that names a link and a joint must name one place."""
    ids = [i for i, f in enumerate(model.frames) if f.name == frame]
    if not ids:
        frames = ", ".join(f.name for f in model.frames if f.name != "universe")
        raise RobotError(f"robot {robot} has no frame '{frame}'; its frames: {frames}")
    first = model.frames[ids[0]]
    for i in ids[1:]:
        other = model.frames[i]
        if other.parentJoint != first.parentJoint or not other.placement.isApprox(
            first.placement, 1e-12
        ):
            kinds = sorted({_frame_kind(model.frames[j]) for j in ids})
            what = "both a joint and a link" if kinds == ["joint", "link"] else f"{len(ids)} frames"
            offset = np.linalg.norm(other.placement.translation - first.placement.translation)
            raise RobotError(
                f"robot {robot}: frame '{frame}' names {what}, at different places "
                f"({offset * 1e3:.1f} mm apart); rename one in the URDF or attach the tool to "
                "another frame"
            )
    # the same place under two names: the link's frame if there is one
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return bodies[0] if bodies else ids[0]


def _frame_kind(frame: pin.Frame) -> str:
    if frame.type == pin.FrameType.BODY:
        return "link"
    if frame.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT):
        return "joint"
    return "frame"


class _Captured:
    def __init__(self) -> None:
        self._text = ""

    def text(self) -> str:
        return self._text


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[_Captured]:
    """Hold back what C++ code writes to the process's stderr (file descriptor 2).

    The URDF parser under pinocchio (urdfdom) prints its diagnosis there, past Python; the
    loader reports the problem itself, in one line. The captured text is kept for that.
    (The descriptor is shared by the whole process: another thread's stderr output in these
    few milliseconds would be captured too.)
    """
    captured = _Captured()
    fd = 2  # C's stderr, whatever sys.stderr is
    try:
        saved = os.dup(fd)
    except OSError:  # no descriptor 2 at all: nothing to hide
        yield captured
        return
    with tempfile.TemporaryFile() as sink:
        try:
            if sys.stderr is not None:
                sys.stderr.flush()  # Python's own buffered output goes out first
            os.dup2(sink.fileno(), fd)
            yield captured
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            sink.seek(0)
            captured._text = sink.read().decode("utf-8", "replace")


def _first_error(text: str) -> str:
    """The first ``Error:`` line of urdfdom (its diagnosis) without the prefix, or ``""``."""
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("Error:"):
            return line[len("Error:") :].strip()
    return ""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _check_urdf_text(urdf: Path) -> tuple[MimicJoint, ...]:
    """What the URDF parser would refuse in many lines, refused here in one; the mimic joints.

    A xacro file (not URDF until expanded), a ``<limit>`` without ``velocity`` on a moving
    joint (the URDF parser refuses the whole file); XML that is not URDF at all
    (:func:`urdf_link_names`). Returns the ``<mimic>`` joints.
    """
    root = _urdf_root(urdf)
    xacro = urdf.name.lower().endswith(".xacro") or any(
        str(e.tag).startswith("{" + _XACRO_NS + "}") for e in root.iter()
    )
    if xacro:
        raise RobotError(
            f"cannot read URDF {urdf}: it is a xacro file; expand it to URDF first "
            f"(xacro {urdf.name} > {urdf.name.removesuffix('.xacro').removesuffix('.urdf')}.urdf)"
        )
    mimic = []
    for joint in root.findall("joint"):
        name = joint.get("name", "?")
        kind = joint.get("type", "")
        limit = joint.find("limit")
        if kind in ("revolute", "prismatic", "continuous") and limit is not None:
            if limit.get("velocity") is None:
                unit = "m/s" if kind == "prismatic" else "rad/s"
                raise RobotError(
                    f"cannot read URDF {urdf}: joint '{name}' has a <limit> without velocity "
                    f'(URDF requires it; add velocity="..." in {unit})'
                )
        m = joint.find("mimic")
        if m is not None and kind != "fixed":
            try:
                mult = float(m.get("multiplier", "1"))
                offset = float(m.get("offset", "0"))
            except ValueError:
                raise RobotError(
                    f"cannot read URDF {urdf}: the <mimic> of joint '{name}' has a "
                    "multiplier or offset that is not a number"
                ) from None
            mimic.append(MimicJoint(name, m.get("joint", "?"), mult, offset))
    return tuple(mimic)


def _urdf_root(urdf: Path) -> ET.Element:
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        line = exc.position[0]
        raise RobotError(f"cannot read URDF {urdf}: not valid XML (line {line})") from None
    if root.tag != "robot":
        raise RobotError(f"cannot read URDF {urdf}: its root element is <{root.tag}>, not <robot>")
    return root


def reach_bound(robot: Robot) -> float:
    """The sum of the link lengths from the base to the TCP [m]: no configuration gets farther.

    Revolute joints add the length of the placement before them; a prismatic joint also adds
    its largest travel (``inf`` when unbounded).
    """
    model = robot.model
    frame = model.frames[robot.tcp_frame_id]
    total = float(np.linalg.norm(frame.placement.translation))
    joint = frame.parentJoint
    while joint > 0:
        total += float(np.linalg.norm(model.jointPlacements[joint].translation))
        jm = model.joints[joint]
        if jm.shortname().startswith(("JointModelP", "JointModelTranslation")):
            lo = model.lowerPositionLimit[jm.idx_q : jm.idx_q + jm.nq]
            hi = model.upperPositionLimit[jm.idx_q : jm.idx_q + jm.nq]
            total += float(np.max(np.maximum(np.abs(lo), np.abs(hi))))
        joint = model.parents[joint]
    return total
