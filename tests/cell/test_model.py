"""The collision model: shapes, pairs, distances, bounds."""

from __future__ import annotations

import warnings

import coal
import numpy as np
import pinocchio as pin
import pytest

from sprayplan.cell import (
    BUILTIN_GUN_SHAPES,
    Cell,
    Obstacle,
    PairKind,
    build_collision_model,
    lower_bounds,
    panel_body,
)
from sprayplan.cell.model import joint_poses
from sprayplan.errors import RobotError

from .cellkit import build, visual_only


def test_builtin_urdf_has_collision_shapes_larger_than_its_visuals(urdf, model):
    cm = build_collision_model(urdf, model, gun=BUILTIN_GUN_SHAPES["painter6"])
    assert cm.source == "collision"
    vis = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL)
    col = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
    assert col.ngeoms == vis.ngeoms
    for v, c in zip(vis.geometryObjects, col.geometryObjects, strict=True):
        # each collision shape holds its visual with 10 mm to spare on every side
        assert v.parentJoint == c.parentJoint
        gv, gc = v.geometry, c.geometry
        if isinstance(gv, coal.Box):
            assert np.allclose(gc.halfSide - gv.halfSide, 0.01, atol=1e-6)
        else:
            assert abs(gc.radius - gv.radius - 0.01) < 1e-6
            assert abs(gc.halfLength - gv.halfLength - 0.01) < 1e-6


def test_visual_fallback_is_noted_and_warned(urdf, tmp_path):
    urdf = visual_only(urdf, tmp_path)
    model = pin.buildModelFromUrdf(str(urdf))
    with pytest.warns(UserWarning, match="no <collision> shapes"):
        cm = build_collision_model(urdf, model, gun=BUILTIN_GUN_SHAPES["painter6"])
    assert cm.source == "visual"
    assert np.allclose(cm.padding[: cm.n_robot], 0.01)
    # at the neutral pose the wrist housing touches the flange: not checked, and said why
    reasons = {(a, b): r for a, b, r in cm.excluded}
    assert "reference pose" in reasons[("link_4/link_4_1", "link_6/link_6_0")]


def test_hand_placed_box_distance(urdf, model):
    # link_1_0: cylinder r = 0.3, length 0.12, axis z, centred 0.56 m up (joint 1 at 0.5 m)
    probe = Obstacle.box("probe", [0.3 + 0.1 + 0.05, 0.0, 0.56], [0.1, 0.1, 0.04])
    cm = build(urdf, model, Cell(obstacles=(probe,)))
    k = next(i for i in range(cm.n_pairs) if cm.pair_labels(i) == ("link_1/link_1_0", "probe"))
    for q1 in (0.0, 0.7, -2.0):  # the cylinder is round about joint 1's axis
        q = np.array([q1, 0, 0, 0, 0, 0])
        d = cm.padded_distances(q, np.array([k]))[0]
        assert abs(d - (0.1 - 0.01)) < 1e-6  # 100 mm gap less the 10 mm padding


def test_pairs_exclude_parent_child_and_include_gun_part(urdf, model):
    part = [panel_body([1.8, 0, 1.2], [-1, 0, 0], [0, 0, 1], 1.0, 1.0)]
    cm = build(urdf, model, part=part)
    labels = {cm.pair_labels(k) for k in range(cm.n_pairs)}
    assert ("link_2/link_2_0", "link_3/link_3_0") not in labels  # parent and child
    assert ("link_2/link_2_0", "link_4/link_4_0") in labels
    gun_part = {cm.pair_labels(k) for k in range(cm.n_pairs) if cm.kinds[k] is PairKind.GUN_PART}
    assert gun_part == {("link_6/link_6_2", "part"), ("link_6/link_6_3", "part")}
    reasons = {(a, b): r for a, b, r in cm.excluded}
    assert reasons[("link_4/link_4_1", "link_6/link_6_1")] == "ignored by request"
    assert ("link_4/link_4_1", "link_6/link_6_2") in labels  # the gun stays checked
    assert reasons[("link_5/link_5_0", "link_6/link_6_2")] == "1 joint(s) apart"


def test_unknown_gun_name_lists_links(urdf, model):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        with pytest.raises(RobotError, match="link_6"):
            build_collision_model(urdf, model, gun=("nozzle",))


def test_batched_fk_matches_pinocchio(urdf, model):
    cm = build(urdf, model)
    rng = np.random.default_rng(3)
    q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, (20, 6))
    R, t = joint_poses(cm, q)
    data = model.createData()
    for s in range(len(q)):
        pin.forwardKinematics(model, data, q[s])
        for j in range(model.njoints):
            assert np.allclose(t[s, j], data.oMi[j].translation, atol=1e-12)
            assert np.allclose(R[s, j], data.oMi[j].rotation, atol=1e-12)


def test_lower_bounds_never_exceed_exact_distances(urdf, model, pillar_cell):
    part = [panel_body([1.8, 0, 1.2], [-1, 0, 0], [0, 0, 1], 1.0, 1.0)]
    cm = build(urdf, model, pillar_cell, part)
    rng = np.random.default_rng(4)
    q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, (150, 6))
    lb = lower_bounds(cm, q)
    exact = np.array([cm.padded_distances(x) for x in q])
    apart = exact > 0
    assert np.all(lb[apart] <= exact[apart] + 1e-9)


def test_motion_bound_holds_for_random_steps(urdf, model, pillar_cell):
    cm = build(urdf, model, pillar_cell)
    rng = np.random.default_rng(5)
    for _ in range(100):
        q0 = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        dq = rng.normal(scale=0.05, size=6)
        d0, d1 = cm.padded_distances(q0), cm.padded_distances(q0 + dq)
        bound = np.abs(dq) @ cm.weights.T
        ok = (d0 > 0) & (d1 > 0)
        assert np.all(np.abs(d1 - d0)[ok] <= bound[ok] + 1e-9)


def test_independent_coal_distance_of_gun_to_forearm(urdf, model):
    # gun folded back toward the forearm's wrist housing: under the clearance
    q = np.array([0.0, 0.0, 0.0, 0.52333333, 0.9952381, 3.14])
    cm = build(urdf, model)
    assert cm.source == "collision"  # the URDF's own collision shapes, not padded visuals
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
    data, gdata = model.createData(), geom.createData()
    pin.updateGeometryPlacements(model, data, geom, gdata, q)
    a, b = geom.getGeometryId("link_4_1"), geom.getGeometryId("link_6_2")
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    ga, gb = geom.geometryObjects[a].geometry, geom.geometryObjects[b].geometry
    Ma, Mb = gdata.oMg[a], gdata.oMg[b]
    d = coal.distance(
        ga,
        coal.Transform3s(Ma.rotation, Ma.translation),
        gb,
        coal.Transform3s(Mb.rotation, Mb.translation),
        req,
        res,
    )
    k = next(
        i for i in range(cm.n_pairs) if cm.pair_labels(i) == ("link_4/link_4_1", "link_6/link_6_2")
    )
    assert abs(cm.padded_distances(q, np.array([k]))[0] - d) < 1e-9
    assert not cm.is_valid(q)


def test_mesh_obstacle_gives_the_same_distance_as_the_box_it_meshes(urdf, model, tmp_path):
    import trimesh

    path = tmp_path / "probe.stl"
    trimesh.creation.box(extents=[0.1, 0.1, 0.04]).export(path)
    box = Obstacle.box("probe", [0.45, 0.0, 0.56], [0.1, 0.1, 0.04])
    mesh = Obstacle.mesh("probe", path, xyz=[0.45, 0.0, 0.56], rpy_deg=[0, 0, 90])
    q = np.array([0.3, 0.2, -0.1, 0.0, 0.5, 0.0])
    d = [build(urdf, model, Cell(obstacles=(ob,))).padded_distances(q) for ob in (box, mesh)]
    assert np.allclose(d[0], d[1], atol=1e-6)
