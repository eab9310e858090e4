"""What the motors see: the joint torque through a gearbox, with rotor inertia and friction.

The drive model is the one of Siciliano, Sciavicco, Villani and Oriolo, *Robotics: Modelling,
Planning and Control* (Springer 2009): its Lagrange formulation (Chap. 7) adds the rotors'
inertia, reflected through the gear ratio, to the link inertia and puts viscous and Coulomb
(static) friction on the joint side; its joint-space control (Chap. 8) gives the motor torque as
the joint torque divided by the gear ratio (``tau_m = K_r^-1 tau``, ideal transmission). Per
joint ``i``, at every sample::

    tau_joint = RNEA(q, qd, qdd) + I_m N^2 qdd + F_v qd + F_c tanh(qd / v_s)   [N m, joint side]
    tau_motor = tau_joint / (N eta)                                            [N m, motor side]

* ``RNEA`` is the link-side inverse dynamics of :mod:`sprayplan.analysis.dynamics` (gravity
  included); ``I_m N^2 qdd`` is pinocchio's ``model.armature`` term (a copy of the model with
  ``armature = I_m N^2``): only the diagonal term, the usual simplification for large gear
  ratios; the rotors' couplings with the moving links are neglected.
* ``N`` is the gear ratio (motor speed / joint speed) and ``I_m`` the inertia about the motor axis
  of what turns at motor speed (rotor, brake, the reducer's input stage).
* ``F_v`` and ``F_c`` are viscous and Coulomb friction as seen at the joint. ``sign(qd)`` is
  smoothed to ``tanh(qd / v_s)`` with ``v_s`` = :attr:`MotorModel.coulomb_velocity` (0.01 rad/s
  by default, 0.6 deg/s, under 1 % of any painter6 joint's speed limit): zero at rest, equal to
  ``sign(qd)`` within 1e-4 above 0.05 rad/s.
* ``eta`` is a constant transmission efficiency, 1 by default (Siciliano's ideal transmission:
  the losses are the friction terms). A constant ``N eta`` divides every method's torque on a
  joint alike, so neither the gear ratio nor ``eta`` changes a ratio between two methods: only
  the reflected inertia and the friction do.

The drive data (:class:`~sprayplan.kinematics.drives.MotorModel`, painter6's estimates, the
scenario's ``motor:`` block) live in :mod:`sprayplan.kinematics.drives`, re-exported here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..kinematics.drives import (
    BUILTIN_MOTORS,
    MOTOR_FIELDS,
    PAINTER6_MOTOR,
    MotorModel,
    motor_for,
    read_motor,
)
from ..kinematics.robot import Robot
from ..planning.trajectory import Trajectory
from .dynamics import TorqueProfile, joint_torques

INERTIA_FACTORS = tuple(float(x) for x in np.round(np.linspace(0.0, 3.0, 13), 12))
"""Rotor-inertia factors of the sensitivity sweep: 0 to 3x the estimate in steps of 0.25."""

__all__ = [
    "MotorModel",
    "MotorProfile",
    "PAINTER6_MOTOR",
    "BUILTIN_MOTORS",
    "motor_for",
    "motor_torques",
    "read_motor",
    "MOTOR_FIELDS",
    "MotorSensitivity",
    "INERTIA_FACTORS",
    "rms_reduction",
    "reduction_sweep",
    "armature_model",
    "sentence",
]


@dataclass(frozen=True, eq=False)
class MotorProfile:
    """Motor torques along a trajectory, with their parts.

    The part arrays are joint side (before the gearbox), so that any rotor-inertia factor can be
    re-evaluated without a new inverse dynamics pass (:meth:`rms_at`).

    Attributes:
        t: (M,) times [s].
        tau: (M, n) motor torque ``tau_joint / (N eta)`` [N m, at the motor].
        tau_link: (M, n) link-side RNEA torque, gravity included [N m, joint side].
        tau_armature: (M, n) reflected rotor inertia term ``I_m N^2 qdd`` [N m, joint side].
        tau_friction: (M, n) friction ``F_v qd + F_c tanh(qd / v_s)`` [N m, joint side].
        rms: (n,) RMS of ``tau`` over time [N m, at the motor].
        peak: (n,) max ``|tau|`` [N m, at the motor].
        joint_names: the n joint names.
        model: the motor model used.
        note: where the link inertias and the motor values come from.
    """

    t: np.ndarray
    tau: np.ndarray
    tau_link: np.ndarray
    tau_armature: np.ndarray
    tau_friction: np.ndarray
    rms: np.ndarray
    peak: np.ndarray
    joint_names: tuple[str, ...]
    model: MotorModel
    note: str = ""
    _scale: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_scale", 1.0 / (self.model.gear_ratio * self.model.efficiency))

    @property
    def tau_joint(self) -> np.ndarray:
        """(M, n) the torque the gearbox output delivers to the joint [N m]."""
        return self.tau_link + self.tau_armature + self.tau_friction

    def motor_torque_at(self, inertia_factor: float = 1.0, friction: bool = True) -> np.ndarray:
        """(M, n) motor torque with the rotor inertia times ``inertia_factor`` [N m, motor]."""
        joint = self.tau_link + inertia_factor * self.tau_armature
        if friction:
            joint = joint + self.tau_friction
        return joint * self._scale

    def rms_at(self, inertia_factor: float = 1.0, friction: bool = True) -> np.ndarray:
        """(n,) RMS motor torque with the rotor inertia times ``inertia_factor`` [N m, motor]."""
        return _rms(self.motor_torque_at(inertia_factor, friction))


def sentence(text: str) -> str:
    """``text`` as a sentence: first letter upper case, a full stop at the end."""
    text = text.strip()
    if not text:
        return ""
    return text[0].upper() + text[1:] + ("" if text.endswith(".") else ".")


def _rms(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(a**2, axis=0)) if len(a) else np.zeros(a.shape[1])


def _peak(a: np.ndarray) -> np.ndarray:
    return np.max(np.abs(a), axis=0) if len(a) else np.zeros(a.shape[1])


def armature_model(robot: Robot, motor: MotorModel) -> pin.Model:
    """A copy of ``robot``'s pinocchio model with ``armature`` += ``I_m N^2`` (robot untouched)."""
    motor.check_robot(robot)
    model = robot.model.copy()
    model.armature = np.array(robot.model.armature, dtype=float) + motor.armature
    return model


def motor_torques(
    robot: Robot,
    trajectory: Trajectory,
    motor: MotorModel,
    link: TorqueProfile | None = None,
) -> MotorProfile:
    """Motor torques at every sample of ``trajectory`` (see the module's equations).

    Args:
        robot: the robot the trajectory was planned for.
        trajectory: its ``q``, ``qd`` and ``qdd`` are used as they are.
        motor: the drives, one value per joint of ``robot``.
        link: the link-side profile of the same trajectory, if already computed
            (:func:`sprayplan.analysis.dynamics.joint_torques`); computed here if ``None``.

    Returns:
        The motor-side profile with its parts, RMS and peak per joint.

    Raises:
        ScenarioError: ``motor`` has another number of joints than ``robot``.
    """
    motor.check_robot(robot)
    if link is None:
        link = joint_torques(robot, trajectory)
    model = armature_model(robot, motor)
    data = model.createData()
    q, qd, qdd = trajectory.q, trajectory.qd, trajectory.qdd
    with_armature = np.empty_like(link.tau)
    for k in range(len(q)):
        with_armature[k] = pin.rnea(model, data, q[k], qd[k], qdd[k])
    armature = with_armature - link.tau
    friction = motor.friction(qd)
    tau = (link.tau + armature + friction) / (motor.gear_ratio * motor.efficiency)
    note = f"{link.note} {sentence(motor.note)}" if motor.note else link.note
    return MotorProfile(
        t=np.asarray(trajectory.t, dtype=float),
        tau=tau,
        tau_link=link.tau,
        tau_armature=armature,
        tau_friction=friction,
        rms=_rms(tau),
        peak=_peak(tau),
        joint_names=tuple(trajectory.joint_names),
        model=motor,
        note=note,
    )


def rms_reduction(
    method: MotorProfile, baseline: MotorProfile, inertia_factor: float = 1.0
) -> np.ndarray:
    """(n,) ``1 - RMS(method) / RMS(baseline)`` of the motor torque, per joint [-].

    Positive where ``method`` needs less RMS motor torque than ``baseline``; the rotor inertia
    of both is taken times ``inertia_factor``. ``nan`` where the baseline's RMS is 0.
    """
    a, b = method.rms_at(inertia_factor), baseline.rms_at(inertia_factor)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b > 0, 1.0 - a / b, np.nan)


@dataclass(frozen=True, eq=False)
class MotorSensitivity:
    """How one method's RMS motor-torque reduction against others depends on the rotor inertia.

    Attributes:
        method: the method whose reduction is given (the look-ahead).
        factors: (K,) rotor-inertia factors, 1 = the motor model's estimate [-].
        reductions: baseline name -> (K, n) ``1 - RMS(method) / RMS(baseline)`` per factor
            and joint [-].
        armature: (n,) the reflected inertia ``I_m N^2`` at factor 1 [kg m^2].
    """

    method: str
    factors: np.ndarray
    reductions: dict[str, np.ndarray]
    armature: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready lists."""
        return {
            "method": self.method,
            "inertia_factors": [float(f) for f in self.factors],
            "reflected_inertia_kg_m2": [float(x) for x in self.armature],
            "rms_reduction": {
                name: [[float(x) for x in row] for row in red]
                for name, red in self.reductions.items()
            },
        }


def reduction_sweep(
    name: str,
    method: MotorProfile,
    baselines: dict[str, MotorProfile],
    factors: Sequence[float] = INERTIA_FACTORS,
) -> MotorSensitivity:
    """:func:`rms_reduction` of ``method`` against each baseline at every rotor-inertia factor.

    The torque is linear in the rotor inertia, so the sweep re-uses each profile's parts
    (no inverse dynamics is run again).
    """
    f = np.asarray(factors, dtype=float)
    reductions = {
        b: np.array([rms_reduction(method, prof, x) for x in f]) for b, prof in baselines.items()
    }
    return MotorSensitivity(name, f, reductions, method.model.armature)
