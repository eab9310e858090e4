"""Drive trains: gear ratio, rotor inertia and friction of each joint's motor.

:class:`MotorModel` is the data (per joint, SI units); the built-in ``painter6`` has one
(:data:`PAINTER6_MOTOR`, estimates), a URDF robot none unless its scenario gives a
``motor:`` block (:func:`read_motor`). What the motors see along a trajectory is
:mod:`sprayplan.analysis.motor`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ScenarioError
from .robot import Robot
from .robots import BUILTINS, urdf_path

if TYPE_CHECKING:  # pragma: no cover
    from ..yamldoc import Key, Reader

__all__ = [
    "MotorModel",
    "PAINTER6_MOTOR",
    "BUILTIN_MOTORS",
    "MOTOR_FIELDS",
    "motor_for",
    "read_motor",
]

MOTOR_FIELDS = ("gear_ratio", "rotor_inertia", "viscous", "coulomb", "efficiency")
"""The fields of a scenario's ``motor:`` block (the first two required)."""


_DEFAULT_COULOMB_VELOCITY = 0.01  # rad/s: scale of the tanh that smooths sign(qd)


def _frozen(value: float | Sequence[float] | np.ndarray, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ScenarioError(f"motor.{name}", value, f"needs 1 or {n} values, got {arr.size}")
    arr = arr.copy()
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class MotorModel:
    """The drive of every joint: gear ratio, rotor inertia, friction.

    Per-joint fields accept a scalar (broadcast by :meth:`uniform`) or one value per joint; they
    are stored as read-only (n,) arrays.

    Attributes:
        gear_ratio: (n,) ``N`` = motor speed / joint speed [-], > 0.
        rotor_inertia: (n,) ``I_m``, inertia turning at motor speed (rotor, brake, reducer
            input), about the motor axis [kg m^2], >= 0. The joint sees ``I_m N^2``.
        viscous: (n,) viscous friction ``F_v`` at the joint [N m s/rad], >= 0.
        coulomb: (n,) Coulomb friction ``F_c`` at the joint [N m], >= 0.
        efficiency: (n,) constant transmission efficiency ``eta`` in (0, 1] [-].
        coulomb_velocity: ``v_s`` of ``tanh(qd / v_s)``, the smoothed ``sign(qd)`` [rad/s], > 0.
        note: where the values come from (shown with every motor-side figure).
        estimated: True when the values are estimates, not data of a real drive.
    """

    gear_ratio: np.ndarray
    rotor_inertia: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    efficiency: np.ndarray
    coulomb_velocity: float = _DEFAULT_COULOMB_VELOCITY
    note: str = ""
    estimated: bool = False

    def __post_init__(self) -> None:
        n = np.asarray(self.gear_ratio).size
        for name in ("gear_ratio", "rotor_inertia", "viscous", "coulomb", "efficiency"):
            arr = _frozen(getattr(self, name), n, name)
            if not np.all(np.isfinite(arr)):
                raise ScenarioError(f"motor.{name}", arr.tolist(), "values must be finite")
            object.__setattr__(self, name, arr)
        if not np.all(self.gear_ratio > 0):
            raise ScenarioError("motor.gear_ratio", self.gear_ratio.tolist(), "must be > 0")
        for name in ("rotor_inertia", "viscous", "coulomb"):
            if not np.all(getattr(self, name) >= 0):
                raise ScenarioError(f"motor.{name}", getattr(self, name).tolist(), "must be >= 0")
        if not np.all((self.efficiency > 0) & (self.efficiency <= 1)):
            raise ScenarioError("motor.efficiency", self.efficiency.tolist(), "must be in (0, 1]")
        v = self.coulomb_velocity
        if not (np.isfinite(v) and v > 0):
            raise ScenarioError("motor.coulomb_velocity", v, "must be a finite number > 0 [rad/s]")

    @classmethod
    def uniform(
        cls,
        n: int,
        gear_ratio: float | Sequence[float],
        rotor_inertia: float | Sequence[float],
        viscous: float | Sequence[float] = 0.0,
        coulomb: float | Sequence[float] = 0.0,
        efficiency: float | Sequence[float] = 1.0,
        **kwargs: Any,
    ) -> MotorModel:
        """A model for ``n`` joints; each scalar is broadcast to every joint."""
        return cls(
            _frozen(gear_ratio, n, "gear_ratio"),
            _frozen(rotor_inertia, n, "rotor_inertia"),
            _frozen(viscous, n, "viscous"),
            _frozen(coulomb, n, "coulomb"),
            _frozen(efficiency, n, "efficiency"),
            **kwargs,
        )

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return int(self.gear_ratio.size)

    @property
    def armature(self) -> np.ndarray:
        """(n,) reflected inertia ``I_m N^2`` at the joint [kg m^2] (pinocchio's ``armature``)."""
        return self.rotor_inertia * self.gear_ratio**2

    def scaled(self, inertia_factor: float) -> MotorModel:
        """The same model with the rotor inertia times ``inertia_factor`` (>= 0)."""
        return replace(self, rotor_inertia=self.rotor_inertia * float(inertia_factor))

    def friction(self, qd: np.ndarray) -> np.ndarray:
        """Joint-side friction ``F_v qd + F_c tanh(qd / v_s)`` for velocities ``qd`` [N m]."""
        qd = np.asarray(qd, dtype=float)
        return self.viscous * qd + self.coulomb * np.tanh(qd / self.coulomb_velocity)

    def check_robot(self, robot: Robot) -> None:
        """Raise :class:`ScenarioError` unless the model has one value per joint of ``robot``."""
        if self.n_joints != robot.n_joints:
            raise ScenarioError(
                "motor",
                self.n_joints,
                f"the motor model has {self.n_joints} joints, robot {robot.name} has "
                f"{robot.n_joints}",
            )

    def describe(self) -> dict[str, Any]:
        """The values as plain JSON-ready lists, with the derived reflected inertia."""
        return {
            "gear_ratio": self.gear_ratio.tolist(),
            "rotor_inertia_kg_m2": self.rotor_inertia.tolist(),
            "reflected_inertia_kg_m2": self.armature.tolist(),
            "viscous_N_m_s_rad": self.viscous.tolist(),
            "coulomb_N_m": self.coulomb.tolist(),
            "efficiency": self.efficiency.tolist(),
            "coulomb_velocity_rad_s": self.coulomb_velocity,
            "estimated": self.estimated,
            "note": self.note,
        }


PAINTER6_MOTOR = MotorModel.uniform(
    6,
    gear_ratio=(150.0, 150.0, 130.0, 50.0, 45.0, 40.0),
    rotor_inertia=(1.2e-3, 1.6e-3, 0.8e-3, 0.25e-3, 0.20e-3, 0.15e-3),
    coulomb=(120.0, 180.0, 100.0, 16.0, 12.0, 8.0),
    viscous=(53.0, 86.0, 41.0, 2.3, 1.5, 0.92),
    note=(
        "the motor model of painter6 (gear ratios, rotor inertias, friction) is an estimate of "
        "the class, not data of a real drive"
    ),
    estimated=True,
)
"""painter6's drives: estimates of the class, like its link inertias (no public data exists).

Joints 1-6, joint-side friction:

================ ====== ====== ====== ====== ====== ======
                 J1     J2     J3     J4     J5     J6
================ ====== ====== ====== ====== ====== ======
gear ratio N     150    150    130    50     45     40
I_m [1e-3 kg m²] 1.2    1.6    0.8    0.25   0.20   0.15
I_m N² [kg m²]   27     36     13.5   0.63   0.41   0.24
F_c [N m]        120    180    100    16     12     8
F_v [N m s/rad]  53     86     41     2.3    1.5    0.92
================ ====== ====== ====== ====== ====== ======

How the values were chosen, and the public facts behind their orders of magnitude:

* Gear ratio: painter6's joint speed limits (URDF ``velocity``: 130, 120, 140, 400, 450, 500
  deg/s) times ``N`` give 3000-3400 rpm at every motor. Yaskawa's Sigma-II SGMSH servomotors
  (1.0-5.0 kW) are rated at 3000 rpm, 5000 rpm maximum (Sigma II User's Manual, Sec. 8.1.4).
  The ratios of axes 1-3 lie within those Nabtesco catalogues for its RV-E reducers, the usual
  drive of the main axes of arms this size (speed ratios from about 30 on the RV-6E to 192.4
  on the RV-450E).
* Rotor inertia: the motors must deliver the joint's peak torque over ``N`` (up to 17, 46 and
  11 N m at the motors of J1-J3 on the paper's path, over every method compared); Yaskawa's
  SGMSH motors of 2-5 kW (peak 19-48 N m) have rotor inertias of 3.2-12.3e-4 kg m² (same
  manual). ``I_m`` adds a holding brake and the reducer's input stage to such a rotor.
* The resulting load-to-rotor inertia ratio (link inertia / ``N²`` / ``I_m``) on the paper's
  path is 8-16 (J1), 7-10 (J2), 4.4 (J3) and at most 1 on the wrist; Parker recommends at most
  10 for servomotors (Parker Electromechanical knowledge base, "Inertia Ratio"). On painter6
  the reflected inertia is thus 6-23 % of the link inertia about J1-J3, and 1, 4 and 17 times
  that of the light wrist (0.6, 0.1 and 0.01 kg m² about J4, J5, J6). For scale, the PUMA
  560's rotors reflect 0.78, 2.3 and 0.58 kg m² onto joints 1-3 (200e-6 kg m² times gear
  ratios 62.6, 107.8 and 53.7: Corke and Armstrong-Helouvry, "A search for consensus among
  model parameters reported for the PUMA 560 robot", ICRA 1994, as in Corke's Robotics
  Toolbox ``mdl_puma560``), against link inertias of about 1.5-3.2, 2.1-2.9 and 0.36 kg m²
  from the same parameters.
* Friction: chosen, not measured: Coulomb friction 2 % of the joint's peak torque (URDF
  ``effort``: 6000, 9000, 5000, 800, 600, 400 N m), viscous friction another 2 % at the joint's
  speed limit. For scale, the PUMA 560's motor-side values (same sources) seen at the joint
  (times ``N`` and ``N²``) are 26, 11 and 6 N m Coulomb and 5.8, 9.5 and 4.0 N m s/rad viscous
  on joints 1-3.
* Efficiency 1 (the friction terms are the losses).
"""

BUILTIN_MOTORS: dict[str, MotorModel] = {"painter6": PAINTER6_MOTOR}
"""Built-in robot name -> its motor model."""


def motor_for(robot: Robot) -> MotorModel | None:
    """The motor model of a built-in robot (loaded from its own URDF), else ``None``."""
    model = BUILTIN_MOTORS.get(robot.name)
    if model is None or robot.name not in BUILTINS:
        return None
    if robot.source and robot.source != str(urdf_path(robot.name)):
        return None  # a URDF of the same name is not the built-in
    return model


# ---------------------------------------------------------------------- scenario block
def _non_negative(
    rd: Reader, value: object, keys: Sequence[Key], robot: Robot, unit: str
) -> float | np.ndarray:
    """A scalar >= 0, or one value >= 0 per joint of ``robot``."""
    if isinstance(value, list):
        n = robot.n_joints
        if len(value) != n:
            raise rd.fail(
                keys,
                value,
                f"needs one value or {n} values (one per joint of robot {robot.name}, which has "
                f"{n} joints), got {len(value)}",
            )
        out = np.array(
            [rd.number(x, [*keys, i], unit, positive=False) for i, x in enumerate(value)]
        )
        for i, x in enumerate(out):
            if x < 0:
                raise rd.fail([*keys, i], value[i], f"must be >= 0 [{unit}], got {value[i]}")
        return out
    x = rd.number(value, keys, unit, positive=False)
    if x < 0:
        raise rd.fail(keys, value, f"must be >= 0 [{unit}], got {value}")
    return x


def read_motor(rd: Reader, value: object, robot: Robot) -> MotorModel:
    """The ``motor:`` block of a scenario: the drive of every joint of ``robot``.

    Fields (each a scalar for every joint, or a list of one value per joint)::

        motor:
          gear_ratio: [150, 150, 130, 50, 45, 40]    # -, motor speed / joint speed, > 0
          rotor_inertia: 1.0e-3                      # kg m^2 about the motor axis, >= 0
          viscous: [50, 80, 40, 2, 1.5, 1]           # N m s/rad at the joint (optional, 0)
          coulomb: [120, 180, 100, 16, 12, 8]        # N m at the joint (optional, 0)
          efficiency: 1.0                            # (0, 1] (optional, 1)

    Args:
        rd: the scenario's reader (field names and lines in the messages).
        value: the parsed ``motor`` value.
        robot: the scenario's robot (its joint count).

    Raises:
        ScenarioError: a field is unknown, missing, of the wrong type, length or range.
    """
    keys: list[Key] = ["motor"]
    fields = rd.mapping(value, keys, ("gear_ratio", "rotor_inertia"), MOTOR_FIELDS[2:])
    gear = rd.per_joint(fields["gear_ratio"], [*keys, "gear_ratio"], robot, "-")
    inertia = _non_negative(
        rd, fields["rotor_inertia"], [*keys, "rotor_inertia"], robot, "kg m^2 at the motor"
    )
    viscous: float | np.ndarray = 0.0
    coulomb: float | np.ndarray = 0.0
    efficiency: float | np.ndarray = 1.0
    if fields.get("viscous") is not None:
        viscous = _non_negative(
            rd, fields["viscous"], [*keys, "viscous"], robot, "N m s/rad at the joint"
        )
    if fields.get("coulomb") is not None:
        coulomb = _non_negative(
            rd, fields["coulomb"], [*keys, "coulomb"], robot, "N m at the joint"
        )
    if fields.get("efficiency") is not None:
        efficiency = rd.per_joint(fields["efficiency"], [*keys, "efficiency"], robot, "-")
        if np.any(np.asarray(efficiency) > 1):
            raise rd.fail(
                [*keys, "efficiency"], fields["efficiency"], "must be in (0, 1], got more than 1"
            )
    return MotorModel.uniform(
        robot.n_joints,
        gear,
        inertia,
        viscous,
        coulomb,
        efficiency,
        note=f"motor model from the scenario's motor block ({robot.name})",
    )
