"""Every method on the same path and joint samples, their figures side by side, and the report.

:func:`run_compare` solves the IK once (the planner's samples, Eq. 1) and runs on that joint path:

========================= =========================================================
``lookahead``             the planner (:func:`sprayplan.planning.planner.plan_joint_path`)
``lookahead-paper``       the planner with the paper's Eq. 7 rule
``linear``                the controller's linear move at the scenario's speed
``linear-equal-time``     the same move time-scaled to ``lookahead``'s cycle time
``axis-limited``          the stand-in for the paper's manufacturer's method: the linear
                          move's setpoints, each axis acceleration-limited on its own
                          (:mod:`sprayplan.analysis.standin`)
``toppra``                TOPP-RA, the time-optimal reference (lower bound on time)
========================= =========================================================

Each method gets the same figures (:class:`MethodResult`), computed from its dense output: the
TCP speed from forward kinematics of the output joints, joint accelerations and jerks by finite
differences, torques by inverse dynamics (:mod:`sprayplan.analysis.dynamics`; the built-in robot's
inertias are estimates) and, when the robot has a motor model, motor torques
(:mod:`sprayplan.analysis.motor`: reflected rotor inertia, friction, gear ratio), with the
look-ahead's RMS motor-torque reduction against every other method swept over the rotor inertia
(0 to 3x the model's). A method that fails is reported with its error, not raised. The HTML
report and its PNG figures are written by :mod:`sprayplan.analysis.report`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SprayPlanError
from ..kinematics.ik import JointPath
from ..kinematics.path import CartesianPath
from ..kinematics.robot import Robot
from ..planning.baselines import plan_linear
from ..planning.limits import Limits
from ..planning.methods import REGISTRY
from ..planning.planner import solve_joint_path
from ..planning.results import Plan, PlannerSettings
from ..scenario import Scenario, load_scenario
from .dynamics import TorqueProfile, inertia_note, joint_torques
from .motor import (
    MotorModel,
    MotorProfile,
    MotorSensitivity,
    motor_for,
    motor_torques,
    reduction_sweep,
    rms_reduction,
    sentence,
)
from .standin import STANDIN, STANDIN_LABEL, plan_axis_limited

__all__ = [
    "METHODS",
    "LABELS",
    "REFERENCE",
    "MethodResult",
    "Comparison",
    "run_compare",
    "evaluate",
]

EQUAL_TIME = "linear-equal-time"
"""The linear move time-scaled to the look-ahead's cycle time (compare only)."""

METHODS: tuple[str, ...] = (
    "lookahead",
    "lookahead-paper",
    "linear",
    EQUAL_TIME,
    STANDIN,
    "toppra",
)
"""The methods :func:`run_compare` runs, in table order: the registry's, :data:`EQUAL_TIME` and
the manufacturer's-method stand-in :data:`~sprayplan.analysis.standin.STANDIN`."""

LABELS: dict[str, str] = {
    **{name: info.label for name, info in REGISTRY.items()},
    EQUAL_TIME: "linear move at equal cycle time",
    STANDIN: STANDIN_LABEL,
}

REFERENCE = "lookahead"
"""The method whose motor-torque reduction against the others is reported."""

TORQUE_JOINTS = 3
"""Torque figures are given for the first three joints (the paper's Fig. 5)."""

AT_SPEED_LEVEL = 0.95
"""A sample counts as "at speed" at or above this fraction of the desired speed."""


@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method's plan and figures.

    Attributes:
        name: method name (one of :data:`METHODS`).
        plan: its plan, or ``None`` if it failed.
        error: the failure message, or ``None``.
        planning_time: wall time of the method on the shared joint path [s] (IK excluded).
        duration: cycle time [s].
        duration_ratio: ``duration`` / TOPP-RA's duration (``nan`` without TOPP-RA).
        tcp_speed: (M,) TCP speed by forward kinematics of the output joints [m/s].
        speed_ratio: max ``tcp_speed`` / desired speed.
        acceleration_ratio: (n,) max |joint acceleration| / limit, per joint.
        peak_jerk: (n,) max |joint jerk| per joint, finite differences [rad/s^3].
        fraction_at_speed: fraction of the path length at >= 95 % of the desired speed.
        torques: the link-side torque profile (``None`` if the method failed).
        motors: the motor-side torque profile (``None`` if the method failed or the robot has
            no motor model).
    """

    name: str
    plan: Plan | None
    error: str | None = None
    planning_time: float = float("nan")
    duration: float = float("nan")
    duration_ratio: float = float("nan")
    tcp_speed: np.ndarray | None = None
    speed_ratio: float = float("nan")
    acceleration_ratio: np.ndarray | None = None
    peak_jerk: np.ndarray | None = None
    fraction_at_speed: float = float("nan")
    torques: TorqueProfile | None = None
    motors: MotorProfile | None = None

    @property
    def ok(self) -> bool:
        """True when the method produced a plan."""
        return self.plan is not None

    @property
    def label(self) -> str:
        """A human-readable name."""
        return LABELS.get(self.name, self.name)

    @property
    def worst_acceleration(self) -> float:
        """The largest joint acceleration ratio (``nan`` if failed)."""
        a = self.acceleration_ratio
        return float(np.max(a)) if a is not None and a.size else float("nan")

    @property
    def worst_acceleration_joint(self) -> int | None:
        """0-based index of the joint with the largest acceleration ratio."""
        a = self.acceleration_ratio
        return int(np.argmax(a)) if a is not None and a.size else None

    @property
    def max_jerk(self) -> float:
        """The largest joint jerk over all joints [rad/s^3] (``nan`` if failed)."""
        j = self.peak_jerk
        return float(np.max(j)) if j is not None and j.size else float("nan")

    @property
    def torque_rms(self) -> np.ndarray:
        """(3,) RMS torque of joints 1-3 [N m] (``nan`` if failed)."""
        if self.torques is None:
            return np.full(TORQUE_JOINTS, np.nan)
        return self.torques.rms[:TORQUE_JOINTS]

    @property
    def torque_peak(self) -> np.ndarray:
        """(3,) peak |torque| of joints 1-3 [N m] (``nan`` if failed)."""
        if self.torques is None:
            return np.full(TORQUE_JOINTS, np.nan)
        return self.torques.peak[:TORQUE_JOINTS]

    @property
    def torque_rms_all(self) -> np.ndarray:
        """(n,) RMS torque of every joint [N m] (``nan`` if failed)."""
        return np.full(0, np.nan) if self.torques is None else self.torques.rms

    @property
    def torque_rms_dynamic(self) -> np.ndarray:
        """(n,) RMS of torque minus gravity of every joint [N m] (``nan`` if failed)."""
        return np.full(0, np.nan) if self.torques is None else self.torques.rms_dynamic

    @property
    def torque_peak_all(self) -> np.ndarray:
        """(n,) peak |torque| of every joint, link side [N m] (empty if failed)."""
        return np.full(0, np.nan) if self.torques is None else self.torques.peak

    @property
    def motor_rms(self) -> np.ndarray:
        """(3,) RMS motor torque of joints 1-3 [N m at the motor] (``nan`` without one)."""
        if self.motors is None:
            return np.full(TORQUE_JOINTS, np.nan)
        return self.motors.rms[:TORQUE_JOINTS]

    @property
    def motor_peak(self) -> np.ndarray:
        """(3,) peak |motor torque| of joints 1-3 [N m at the motor] (``nan`` without one)."""
        if self.motors is None:
            return np.full(TORQUE_JOINTS, np.nan)
        return self.motors.peak[:TORQUE_JOINTS]

    @property
    def motor_rms_all(self) -> np.ndarray:
        """(n,) RMS motor torque of every joint [N m at the motor] (empty without one)."""
        return np.full(0, np.nan) if self.motors is None else self.motors.rms

    @property
    def motor_peak_all(self) -> np.ndarray:
        """(n,) peak |motor torque| of every joint [N m at the motor] (empty without one)."""
        return np.full(0, np.nan) if self.motors is None else self.motors.peak

    def to_dict(self) -> dict[str, Any]:
        """The figures as plain JSON-ready values (no arrays of samples)."""

        def arr(a: np.ndarray | None) -> list[float] | None:
            return None if a is None else [float(x) for x in a]

        def motor(a: np.ndarray) -> list[float] | None:
            return None if self.motors is None else arr(a)

        return {
            "method": self.name,
            "error": self.error,
            "planning_time_s": self.planning_time,
            "duration_s": self.duration,
            "duration_ratio_to_toppra": self.duration_ratio,
            "max_tcp_speed_ratio": self.speed_ratio,
            "joint_acceleration_ratio": arr(self.acceleration_ratio),
            "peak_jerk_rad_s3": arr(self.peak_jerk),
            "fraction_at_speed": self.fraction_at_speed,
            "torque_rms_Nm": arr(self.torque_rms),
            "torque_peak_Nm": arr(self.torque_peak),
            "torque_rms_dynamic_Nm": arr(self.torque_rms_dynamic),
            "torque_rms_all_Nm": arr(self.torque_rms_all),
            "torque_peak_all_Nm": arr(self.torque_peak_all),
            "motor_torque_rms_Nm": motor(self.motor_rms),
            "motor_torque_peak_Nm": motor(self.motor_peak),
            "motor_torque_rms_all_Nm": motor(self.motor_rms_all),
            "motor_torque_peak_all_Nm": motor(self.motor_peak_all),
        }


@dataclass(frozen=True, eq=False)
class Comparison:
    """Every method's result on one scenario.

    Attributes:
        scenario: the scenario's name.
        robot: the robot (for joint names and the torque note).
        limits: the limits all methods were checked against.
        joint_path: the shared IK solution.
        ik_time: time of the shared IK (sampling included) [s].
        results: one :class:`MethodResult` per method, in :data:`METHODS` order.
        torque_note: where the inertias come from (see :mod:`sprayplan.analysis.dynamics`).
        motor: the motor model of the motor-side figures, or ``None`` (no motor figures).
        sensitivity: the look-ahead's RMS motor-torque reduction against every other method
            over rotor-inertia factors 0 to 3 (``None`` without a motor model or look-ahead).
    """

    scenario: str
    robot: Robot
    limits: Limits
    joint_path: JointPath
    ik_time: float
    results: tuple[MethodResult, ...]
    torque_note: str = ""
    motor: MotorModel | None = None
    sensitivity: MotorSensitivity | None = None

    def __getitem__(self, name: str) -> MethodResult:
        for r in self.results:
            if r.name == name:
                return r
        raise KeyError(f"no method '{name}'; methods: {', '.join(r.name for r in self.results)}")

    @property
    def methods(self) -> tuple[str, ...]:
        """The method names, in table order."""
        return tuple(r.name for r in self.results)

    @property
    def motor_note(self) -> str:
        """Where the motor-side figures come from, or why there are none."""
        if self.motor is None:
            return (
                f"No motor model for robot {self.robot.name}: link-side torques only (give a "
                "motor: block in the scenario for motor torques)."
            )
        return sentence(self.motor.note) + " Motor torque = (RNEA + I_m N^2 qdd + friction) / N."

    def motor_reduction(
        self, baseline: str, method: str = REFERENCE, inertia_factor: float = 1.0
    ) -> np.ndarray:
        """(n,) ``1 - RMS(method) / RMS(baseline)`` of the motor torque per joint [-].

        ``nan`` when either has no motor figures; the rotor inertia times ``inertia_factor``.
        """
        a, b = self[method].motors, self[baseline].motors
        if a is None or b is None:
            return np.full(self.robot.n_joints, np.nan)
        return rms_reduction(a, b, inertia_factor)

    def table(self) -> str:
        """The comparison as a fixed-width text table, one row per method, notes below."""
        # the torque columns are the first three joints, by name (J1-J3 on painter6; a
        # rail robot's first is its rail)
        first = "/".join(_short(n) for n in self.robot.joint_names[:TORQUE_JOINTS])
        header = [
            "method",
            "time s",
            "/TOPP-RA",
            "v max/vc",
            "acc/lim (joint)",
            "jerk rad/s3",
            "at >=95%",
            f"RMS tau {first} N m",
            f"peak tau {first} N m",
            f"RMS motor {first} N m",
            "plan ms",
        ]
        rows = [header]
        names = self.robot.joint_names
        for r in self.results:
            if not r.ok:
                rows.append([r.name, "failed"] + [""] * (len(header) - 2))
                continue
            j = r.worst_acceleration_joint
            rows.append(
                [
                    r.name,
                    f"{r.duration:.3f}",
                    f"{r.duration_ratio:.4f}",
                    f"{r.speed_ratio:.4f}",
                    f"{r.worst_acceleration:.3f} ({_short(names[j]) if j is not None else '-'})",
                    f"{r.max_jerk:.0f}",
                    f"{100 * r.fraction_at_speed:.1f} %",
                    " / ".join(f"{x:.0f}" for x in r.torque_rms),
                    " / ".join(f"{x:.0f}" for x in r.torque_peak),
                    "-" if r.motors is None else " / ".join(f"{x:.2f}" for x in r.motor_rms),
                    f"{1e3 * r.planning_time:.1f}",
                ]
            )
        widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
        lines = []
        for i, row in enumerate(rows):
            cells = [
                c.ljust(w) if k == 0 else c.rjust(w)
                for k, (c, w) in enumerate(zip(row, widths, strict=True))
            ]
            lines.append("  ".join(cells).rstrip())
            if i == 0:
                lines.append("  ".join("-" * w for w in widths))
        lines.append("")
        lines.append(
            f"{self.scenario}: {len(self.joint_path.s)} samples, "
            f"{self.joint_path.s[-1]:.3f} m, desired speed {self.limits.speed:g} m/s; "
            f"IK once for all methods: {1e3 * self.ik_time:.1f} ms (not in 'plan ms')."
        )
        lines.append(
            "acc/lim > 1: the method breaks a joint acceleration limit; v max/vc from FK of the "
            "output joints; jerk and acceleration by finite differences at the output rate."
        )
        lines.append(f"Torques (link side, RNEA): {self.torque_note}")
        lines.append(f"Motor torques: {self.motor_note}")
        if self.motor is not None and self[REFERENCE].motors is not None:
            parts = []
            for r in self.results:
                if r.name != REFERENCE and r.motors is not None:
                    red = self.motor_reduction(r.name)[:TORQUE_JOINTS]
                    parts.append(f"{r.name} " + "/".join(f"{100 * x:+.1f}" for x in red))
            lines.append(
                f"{REFERENCE}'s RMS motor-torque reduction {first} [%] against: " + "; ".join(parts)
            )
        lines += self.reference_notes()
        for r in self.results:
            if not r.ok:
                lines.append(f"{r.name} failed: {r.error}")
        return "\n".join(lines)

    def reference_notes(self) -> list[str]:
        """What the time-optimal reference breaks or ignores (the /TOPP-RA column's caveat)."""
        ref = next((r for r in self.results if r.name == "toppra" and r.ok), None)
        if ref is None:
            return []
        notes = []
        violation = ref.plan.violation()
        if violation is not None:
            notes.append(
                f"Reference: TOPP-RA's own output breaks a limit ({violation}); it holds the "
                "limits on its grid points, not between them: '/TOPP-RA' compares against a "
                "reference that does not hold every limit."
            )
        if self.limits.joint_jerk is not None:
            notes.append(
                "Reference: TOPP-RA ignores the joint jerk limit (it has no jerk constraint); "
                f"its peak jerk is {ref.max_jerk:.0f} rad/s^3."
            )
        return notes

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready figures of every method."""
        return {
            "scenario": self.scenario,
            "samples": int(len(self.joint_path.s)),
            "length_m": float(self.joint_path.s[-1]),
            "speed_m_s": float(self.limits.speed),
            "ik_time_s": self.ik_time,
            "joint_names": list(self.robot.joint_names),
            "torque_note": self.torque_note,
            "motor_note": self.motor_note,
            "motor_model": None if self.motor is None else self.motor.describe(),
            "motor_rms_reduction": {
                r.name: [float(x) for x in self.motor_reduction(r.name)]
                for r in self.results
                if r.name != REFERENCE and r.motors is not None and self.motor is not None
            },
            "motor_sensitivity": None if self.sensitivity is None else self.sensitivity.to_dict(),
            "methods": [r.to_dict() for r in self.results],
        }


def _short(joint_name: str) -> str:
    digits = "".join(ch for ch in joint_name if ch.isdigit())
    return f"J{digits}" if digits else joint_name


def evaluate(
    name: str,
    plan: Plan,
    robot: Robot,
    limits: Limits,
    planning_time: float,
    reference_duration: float = float("nan"),
    motor: MotorModel | None = None,
) -> MethodResult:
    """The figures of one plan, from its dense output (motor torques when ``motor`` is given)."""
    traj = plan.trajectory
    sp = traj.tcp_speed(robot)
    link = joint_torques(robot, traj)
    return MethodResult(
        name=name,
        plan=plan,
        planning_time=planning_time,
        duration=traj.duration,
        duration_ratio=traj.duration / reference_duration,
        tcp_speed=sp,
        speed_ratio=float(sp.max() / limits.speed),
        acceleration_ratio=np.max(np.abs(traj.qdd), axis=0) / limits.joint_acceleration,
        peak_jerk=np.max(np.abs(traj.qddd), axis=0),
        fraction_at_speed=traj.fraction_at_speed(limits.speed, AT_SPEED_LEVEL),
        torques=link,
        motors=None if motor is None else motor_torques(robot, traj, motor, link),
    )


def run_compare(
    scenario: Scenario | str | os.PathLike[str],
    progress: Callable[[str, float], None] | None = None,
    *,
    tcp_acceleration: float = 2.0,
    motor: MotorModel | None = None,
) -> Comparison:
    """Plan every method of :data:`METHODS` on the same joint path.

    The report is :func:`sprayplan.analysis.report.write_report` of the result.

    Args:
        scenario: a :class:`~sprayplan.scenario.Scenario` or the path of a scenario file.
        progress: optional callback ``progress(message, fraction_done)``, fraction in [0, 1].
        tcp_acceleration: TCP acceleration of the linear move's ramps [m/s^2].
        motor: the motor model for the motor-side figures; if ``None``, the scenario's
            (its ``motor`` attribute, when it has one), else the built-in robot's
            (:func:`sprayplan.analysis.motor.motor_for`), else none.

    Returns:
        The comparison; a method that failed carries its error instead of figures.

    Raises:
        IKError: the path cannot be solved (no method can run).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    robot, path, limits, settings = (
        scenario.robot,
        scenario.path,
        scenario.limits,
        scenario.settings,
    )
    seed_q, name = scenario.seed_q, scenario.name
    if motor is None:
        motor = getattr(scenario, "motor", None) or motor_for(robot)
    if motor is not None:
        motor.check_robot(robot)

    def report(message: str, fraction: float) -> None:
        if progress is not None:
            progress(message, float(min(max(fraction, 0.0), 1.0)))

    report("sampling the path", 0.0)
    clock = time.perf_counter()
    joint_path = solve_joint_path(
        robot,
        path,
        limits,
        settings,
        seed_q,
        lambda stage, fraction: report("inverse kinematics", 0.35 * fraction),
    )
    ik_time = time.perf_counter() - clock

    plans = _plan_every_method(robot, path, limits, settings, joint_path, tcp_acceleration, report)
    report("torques and figures", 0.75)
    results, sensitivity = _figures(plans, robot, limits, motor)

    comparison = Comparison(
        scenario=name,
        robot=robot,
        limits=limits,
        joint_path=joint_path,
        ik_time=ik_time,
        results=tuple(results),
        torque_note=inertia_note(robot),
        motor=motor,
        sensitivity=sensitivity,
    )
    report("done", 1.0)
    return comparison


#: A method's plan (``None`` where it failed), its planning time [s] and its error text.
_Planned = tuple[Plan | None, float, str | None]


def _plan_every_method(
    robot: Robot,
    path: CartesianPath,
    limits: Limits,
    settings: PlannerSettings,
    joint_path: JointPath,
    tcp_acceleration: float,
    report: Callable[[str, float], None],
) -> dict[str, _Planned]:
    """Every method of :data:`METHODS` on ``joint_path``, timed; a failure is kept as text."""
    plans: dict[str, _Planned] = {}

    def run(method: str, fraction: float, fn: Callable[[], Plan]) -> None:
        report(f"planning: {method}", fraction)
        start = time.perf_counter()
        try:
            result = fn()
        except SprayPlanError as exc:
            plans[method] = (None, time.perf_counter() - start, f"{type(exc).__name__}: {exc}")
            return
        plans[method] = (result, time.perf_counter() - start, None)

    def registered(method: str) -> Callable[[], Plan]:
        planner = REGISTRY[method].planner
        return lambda: planner(robot, path, limits, settings, joint_path=joint_path)

    run("lookahead", 0.35, registered("lookahead"))
    run("lookahead-paper", 0.45, registered("lookahead-paper"))
    run(
        "linear",
        0.55,
        lambda: plan_linear(
            robot, path, limits, settings, joint_path=joint_path, tcp_acceleration=tcp_acceleration
        ),
    )
    main = plans["lookahead"][0]
    if main is not None:
        run(
            EQUAL_TIME,
            0.6,
            lambda: plan_linear(
                robot,
                path,
                limits,
                settings,
                joint_path=joint_path,
                tcp_acceleration=tcp_acceleration,
                duration=main.trajectory.duration,
            ),
        )
    else:
        plans[EQUAL_TIME] = (None, float("nan"), "needs the lookahead plan's cycle time")
    run(
        STANDIN,
        0.62,
        lambda: plan_axis_limited(
            robot, path, limits, settings, joint_path=joint_path, tcp_acceleration=tcp_acceleration
        ),
    )
    import toppra  # noqa: F401  (imported before the clock starts: not planning time)

    run("toppra", 0.65, registered("toppra"))
    return plans


def _figures(
    plans: dict[str, _Planned], robot: Robot, limits: Limits, motor: MotorModel | None
) -> tuple[list[MethodResult], object]:
    """Each method's figures against TOPP-RA's duration, and the reduction sweep."""
    ref = plans["toppra"][0]
    ref_duration = ref.trajectory.duration if ref is not None else float("nan")
    results = []
    for method in METHODS:
        p, elapsed, error = plans[method]
        if p is None:
            results.append(MethodResult(method, None, error=error, planning_time=elapsed))
        else:
            results.append(evaluate(method, p, robot, limits, elapsed, ref_duration, motor))
    by_name = {r.name: r for r in results}
    sensitivity = None
    main_motors = by_name[REFERENCE].motors
    if main_motors is not None:
        others = {r.name: r.motors for r in results if r.name != REFERENCE and r.motors is not None}
        sensitivity = reduction_sweep(REFERENCE, main_motors, others)
    return results, sensitivity
