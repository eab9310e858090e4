"""One registry of planning methods: name -> planner, used by scenarios, the CLI and compare.

======================= ==============================================================
``lookahead``           the planner (:func:`sprayplan.planning.planner.plan`), each look-ahead step
                        solved exactly in the phase plane
``lookahead-paper``     the same planner with the paper's Eq. 7 rule
``linear``              the controller's linear move at the set speed, blind to joint limits
                        (:func:`sprayplan.planning.baselines.plan_linear`)
``toppra``              TOPP-RA, the time-optimal reference
                        (:func:`sprayplan.planning.baselines.plan_toppra`; needs ``toppra``)
======================= ==============================================================

Every planner takes the same arguments, ``(robot, path, limits, settings, seed_q, progress, *,
joint_path=None)``, and returns a :class:`~sprayplan.planning.results.Plan`; a given ``joint_path``
(the IK solution on the planner's samples) is reused instead of solved again, so that
:mod:`sprayplan.analysis.compare` runs every method on the same joint samples.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from ..kinematics.ik import JointPath
from ..kinematics.path import CartesianPath
from ..kinematics.robot import Robot
from . import baselines
from .limits import Limits
from .planner import plan, plan_joint_path
from .results import Method, Plan, PlannerSettings

__all__ = ["METHODS", "MethodInfo", "REGISTRY", "method_info", "plan_with"]

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class MethodInfo:
    """A planning method of the registry.

    Attributes:
        name: the name a scenario's ``method`` field and ``--method`` take.
        label: a short description for tables and reports.
        planner: ``planner(robot, path, limits, settings, seed_q, progress, *,
            joint_path=None)``.
        holds_limits: whether the method is designed to hold every joint limit (the linear
            move is not: its output is checked, and a violation reported, like any other).
    """

    name: str
    label: str
    planner: Callable[..., Plan]
    holds_limits: bool = True


def _lookahead(method: Method) -> Callable[..., Plan]:
    def run(
        robot: Robot,
        path: CartesianPath,
        limits: Limits,
        settings: PlannerSettings | None = None,
        seed_q: np.ndarray | None = None,
        progress: Progress | None = None,
        *,
        joint_path: JointPath | None = None,
    ) -> Plan:
        settings = dataclasses.replace(settings or PlannerSettings(), method=method)
        if joint_path is None:
            return plan(robot, path, limits, settings, seed_q, progress)
        return plan_joint_path(robot, path, joint_path, limits, settings)

    return run


REGISTRY: dict[str, MethodInfo] = {
    info.name: info
    for info in (
        MethodInfo("lookahead", "look-ahead (this planner)", _lookahead(Method.LOOKAHEAD)),
        MethodInfo(
            "lookahead-paper", "look-ahead, paper's Eq. 7 rule", _lookahead(Method.LOOKAHEAD_PAPER)
        ),
        MethodInfo("linear", "linear move at the set speed", baselines.plan_linear, False),
        MethodInfo("toppra", "TOPP-RA (time-optimal)", baselines.plan_toppra),
    )
}
"""Every method, by name, in table order."""

METHODS: tuple[str, ...] = tuple(REGISTRY)
"""Every value of a scenario's ``method`` field and of ``--method``."""


def method_info(name: str, field: str = "method") -> MethodInfo:
    """The registry entry of ``name``; a :class:`ScenarioError` on ``field`` if unknown."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ScenarioError(
            field, name, f"unknown method {name!r}; valid: {', '.join(METHODS)}"
        ) from None


def plan_with(
    method: str,
    robot: Robot,
    path: CartesianPath,
    limits: Limits,
    settings: PlannerSettings | None = None,
    seed_q: np.ndarray | None = None,
    progress: Progress | None = None,
    joint_path: JointPath | None = None,
) -> Plan:
    """Plan with the method named ``method`` (see :data:`METHODS`)."""
    info = method_info(method)
    return info.planner(robot, path, limits, settings, seed_q, progress, joint_path=joint_path)
