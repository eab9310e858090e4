"""The cell: collision model of robot, gun, part and obstacles, clearance checks, re-routing.

This room owns the collision side of a program: the cell's description (:class:`Cell`,
:class:`Obstacle`), the collision model built from a URDF through pinocchio and coal
(:func:`build_collision_model`), the clearance checks of joint paths at and between samples
(:func:`check_samples`, :func:`check_motion`, :func:`is_valid`), and the re-routing of joint
moves that collide (:func:`reroute`, with OMPL).

It may import numpy, scipy, pinocchio, coal, trimesh, OMPL (inside :func:`reroute` only),
:mod:`sprayplan.errors` and :mod:`sprayplan.kinematics`, and nothing else of sprayplan: the
painting and planning floors call it, never the other way round.
"""

from .check import (
    ClearanceReport,
    Closest,
    Offence,
    are_valid,
    check_motion,
    check_samples,
    is_valid,
    lower_bounds,
)
from .model import (
    BUILTIN_GUN_SHAPES,
    BUILTIN_IGNORED_PAIRS,
    CollisionModel,
    PairKind,
    build_collision_model,
)
from .reroute import densify, reroute
from .scene import (
    DEFAULT_CLEARANCE,
    Body,
    BodyRole,
    Cell,
    Obstacle,
    ObstacleKind,
    cell_from_mapping,
    mesh_body,
    panel_body,
)

__all__ = [
    "BUILTIN_GUN_SHAPES",
    "BUILTIN_IGNORED_PAIRS",
    "DEFAULT_CLEARANCE",
    "Body",
    "BodyRole",
    "Cell",
    "ClearanceReport",
    "Closest",
    "CollisionModel",
    "Obstacle",
    "ObstacleKind",
    "Offence",
    "PairKind",
    "are_valid",
    "build_collision_model",
    "cell_from_mapping",
    "check_motion",
    "check_samples",
    "densify",
    "is_valid",
    "lower_bounds",
    "mesh_body",
    "panel_body",
    "reroute",
]
