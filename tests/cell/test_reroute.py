"""Re-routing of a joint move around a pillar with OMPL."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sprayplan.cell import check_motion, densify, reroute
from sprayplan.errors import PlanningError

from .cellkit import HOME, build


@pytest.fixture(scope="module")
def move(urdf, model, pillar_cell):
    cm = build(urdf, model, pillar_cell)
    qa, qb = HOME.copy(), HOME.copy()
    qa[0], qb[0] = -0.6, 0.6  # the gun sweeps through the pillar in front of the robot
    return cm, qa, qb, np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)


def _brute_force_clear(cm, model, path) -> bool:
    """Each configuration by coal collide at the clearance (pinocchio computeCollisions with
    security margins on a fresh GeometryData): not the checker's bounds and bisection."""
    data, gdata = model.createData(), cm.geometry.createData()
    for k in range(cm.n_pairs):
        gdata.collisionRequests[k].security_margin = float(cm.required_off[k])
    return not any(pin.computeCollisions(model, data, cm.geometry, gdata, q, True) for q in path)


def test_rerouted_path_around_a_pillar_is_clear(move, model):
    cm, qa, qb, lo, hi = move
    assert not check_motion(cm, np.vstack([qa, qb])).collision_free
    via = reroute(cm, qa, qb, lo, hi, seed=7, time_budget=5.0)
    assert np.array_equal(via[0], qa) and np.array_equal(via[-1], qb)
    assert np.all(via >= lo) and np.all(via <= hi)
    assert check_motion(cm, via).collision_free
    # 1 mm steps: no point of any robot shape moves more than 1 mm between samples
    dense = densify(via, 1e-3, weights=cm.weights.max(axis=0))
    assert len(dense) > 1000
    assert _brute_force_clear(cm, model, dense)
    # and the straight move it replaces fails the same brute-force check
    assert not _brute_force_clear(cm, model, densify(np.vstack([qa, qb]), 0.01))


def test_start_in_collision_is_refused(move):
    cm, qa, qb, lo, hi = move
    inside = HOME.copy()  # gun in the pillar
    with pytest.raises(PlanningError, match="start"):
        reroute(cm, inside, qb, lo, hi)


def test_densify_keeps_ends_and_steps():
    via = np.array([[0.0, 0.0], [1.0, -0.5], [1.0, 0.5]])
    d = densify(via, 0.1)
    assert np.array_equal(d[0], via[0]) and np.array_equal(d[-1], via[-1])
    assert np.max(np.abs(np.diff(d, axis=0))) <= 0.1 + 1e-12
