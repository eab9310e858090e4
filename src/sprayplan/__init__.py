"""sprayplan: look-ahead trajectory planning for spray-painting robots.

Data flows one way::

    scenario file -> Scenario (scenario) -> CartesianPath (path) -> PathSamples
        -> JointPath (ik) -> speed profile (lookahead, filters, timing)
        -> Trajectory (trajectory) -> verified Plan (planner, results) -> files (export)

The public API is re-exported here: :func:`plan` (a robot, a path, limits), and
:func:`load_scenario` / :func:`plan_scenario` (a scenario file). Errors are
:class:`SprayPlanError` subclasses.
"""

__version__ = "0.1.0"

from .errors import (
    AcceptanceError,
    IKError,
    LimitViolation,
    OutputError,
    PathError,
    PlanningError,
    RobotError,
    ScenarioError,
    SprayPlanError,
)
from .kinematics.path import CartesianPath
from .kinematics.robot import Robot
from .planning.limits import Limits
from .planning.methods import METHODS, plan_with
from .planning.planner import plan
from .planning.results import Method, Plan, PlannerSettings
from .planning.trajectory import Trajectory
from .scenario import Scenario, load_scenario, plan_scenario

__all__ = [
    "__version__",
    "plan",
    "plan_with",
    "plan_scenario",
    "load_scenario",
    "METHODS",
    "Method",
    "Plan",
    "PlannerSettings",
    "Scenario",
    "Robot",
    "CartesianPath",
    "Limits",
    "Trajectory",
    "SprayPlanError",
    "ScenarioError",
    "RobotError",
    "PathError",
    "IKError",
    "PlanningError",
    "LimitViolation",
    "AcceptanceError",
    "OutputError",
]
