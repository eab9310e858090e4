"""Joint torques along a trajectory by inverse dynamics (pinocchio's RNEA, gravity included).

``tau = M(q) qdd + C(q, qd) qd + g(q)`` at every output sample, from the trajectory's joint
positions and their finite-difference velocities and accelerations (the numbers a controller
would compute from the exported samples). No friction, no motor inertia, no gun or hose load:
this is the link side; what the motors see (reflected rotor inertia, friction, gear ratio) is
:mod:`sprayplan.analysis.motor`, which builds on these torques.

The torques are only as good as the model's inertias: the built-in ``painter6`` has estimated
link masses and inertias (no public data exists for the GR680 class), so its torques are
indicative, good for comparing methods on the same robot, not for sizing motors. Say so
wherever they are shown (:attr:`TorqueProfile.note`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..kinematics.robot import Robot
from ..planning.trajectory import Trajectory

__all__ = ["TorqueProfile", "joint_torques", "gravity_torques", "inertia_note"]

ESTIMATED_INERTIAS = frozenset({"painter6"})
"""Built-in robots whose link inertias are estimates."""


@dataclass(frozen=True, eq=False)
class TorqueProfile:
    """Joint torques along a trajectory.

    Attributes:
        t: (M,) times [s].
        tau: (M, n) joint torques, gravity included [N m] (N for prismatic joints).
        tau_gravity: (M, n) the gravity part ``g(q)`` [N m].
        rms: (n,) root mean square of ``tau`` over time [N m].
        peak: (n,) max ``|tau|`` [N m].
        rms_dynamic: (n,) RMS of ``tau - tau_gravity`` (inertial and velocity terms) [N m].
        peak_dynamic: (n,) max ``|tau - tau_gravity|`` [N m].
        joint_names: the n joint names.
        note: how far the figures can be trusted (the source of the inertias).
    """

    t: np.ndarray
    tau: np.ndarray
    tau_gravity: np.ndarray
    rms: np.ndarray
    peak: np.ndarray
    rms_dynamic: np.ndarray
    peak_dynamic: np.ndarray
    joint_names: tuple[str, ...]
    note: str

    @property
    def tau_dynamic(self) -> np.ndarray:
        """(M, n) ``tau - tau_gravity`` [N m]."""
        return self.tau - self.tau_gravity


def inertia_note(robot: Robot) -> str:
    """One sentence on where ``robot``'s inertias come from, for every place torques are shown."""
    if robot.name in ESTIMATED_INERTIAS:
        return (
            f"{robot.name}'s link masses and inertias are estimates: the torques are indicative, "
            "for comparing methods on the same robot, not for sizing motors."
        )
    return f"Torques from the inertias of {robot.source or robot.name}; no friction or payload."


def gravity_torques(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Gravity torques ``g(q)``: (m, n) for ``q`` (m, n) [rad], or (n,) for one (n,) [N m]."""
    q = np.asarray(q, dtype=float)
    model, data = robot.model, robot.new_data()
    if q.ndim == 1:
        return np.array(pin.computeGeneralizedGravity(model, data, q))
    return np.array([pin.computeGeneralizedGravity(model, data, qk) for qk in q])


def _rms(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(a**2, axis=0)) if len(a) else np.zeros(a.shape[1])


def _peak(a: np.ndarray) -> np.ndarray:
    return np.max(np.abs(a), axis=0) if len(a) else np.zeros(a.shape[1])


def joint_torques(robot: Robot, trajectory: Trajectory) -> TorqueProfile:
    """Inverse dynamics (RNEA) at every sample of ``trajectory``.

    Args:
        robot: the robot the trajectory was planned for (its pinocchio model and inertias).
        trajectory: the trajectory; its ``q``, ``qd`` and ``qdd`` are used as they are.

    Returns:
        The torque profile with RMS and peak figures per joint.
    """
    model, data = robot.model, robot.new_data()
    q, qd, qdd = trajectory.q, trajectory.qd, trajectory.qdd
    m, n = q.shape
    tau = np.empty((m, n))
    grav = np.empty((m, n))
    for k in range(m):
        tau[k] = pin.rnea(model, data, q[k], qd[k], qdd[k])
        grav[k] = pin.computeGeneralizedGravity(model, data, q[k])
    dyn = tau - grav
    return TorqueProfile(
        t=np.asarray(trajectory.t, dtype=float),
        tau=tau,
        tau_gravity=grav,
        rms=_rms(tau),
        peak=_peak(tau),
        rms_dynamic=_rms(dyn),
        peak_dynamic=_peak(dyn),
        joint_names=tuple(trajectory.joint_names),
        note=inertia_note(robot),
    )
