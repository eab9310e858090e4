"""Speed from the surface (issue 18): the TCP speed along each stroke from its curvature.

The footprint (where the gun axis meets the surface) moves at ``R / (R + h)`` of the TCP speed
over a convex surface of radius ``R`` along the stroke at standoff ``h``, ``R / (R - h)`` over a
concave one; the film model (:mod:`sprayplan.painting.film.deposition`, the truth)
lays ``total_flux /
v_footprint`` across such a stroke; on a flat panel the cap is the painting speed; on the hood,
whose curvature changes along every stroke, the planned TCP speed follows the cap so that the
footprint's speed is even while the TCP's is not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation
from support.paint_checks import _fk, _ray_hits

from sprayplan.errors import ScenarioError
from sprayplan.kinematics.path import CartesianPath
from sprayplan.painting.film.deposition import deposit_naive
from sprayplan.painting.job import load_job
from sprayplan.painting.motion.program import ProgramPath, program_path
from sprayplan.painting.motion.surface_speed import (
    SurfaceSpeed,
    footprint_ratio,
    surface_speed_profile,
)
from sprayplan.painting.paint import paint
from sprayplan.painting.settings import SprayPattern
from tools import gen_parts as gp

ROOT = Path(__file__).resolve().parents[2]


H = 0.2  # standoff [m]


def _arc_poses(radius: float, tcp_radius: float, angles: np.ndarray, centre=(0.0, 0.0, 0.0)):
    """TCP positions on a horizontal circle of ``tcp_radius`` about ``centre``, the gun axis
    along the radius toward the surface of ``radius`` (inward when convex, outward when
    concave), the fan's long axis vertical."""
    c = np.asarray(centre, dtype=float)
    radial = np.column_stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)])
    pos = c + tcp_radius * radial
    z = -radial if tcp_radius > radius else radial
    x = np.tile([0.0, 0.0, 1.0], (len(angles), 1))
    rot = Rotation.from_matrix(np.stack([x, np.cross(z, x), z], axis=2))
    return pos, rot


def _program_path(path: CartesianPath, spans) -> ProgramPath:
    n = len(path.u_waypoints)
    return ProgramPath(path, np.ones(n, dtype=int), np.asarray(spans, float), np.zeros(2), None)


@pytest.mark.parametrize("convex", [True, False], ids=["convex", "concave"])
def test_footprint_ratio_on_a_cylinder_is_r_over_r_plus_or_minus_the_standoff(convex):
    radius = 0.6
    tcp_radius = radius + H if convex else radius - H
    angles = np.arange(0.0, 0.6, 0.004 / tcp_radius)  # a point every 4 mm along the TCP
    pos, rot = _arc_poses(radius, tcp_radius, angles)
    path = CartesianPath(pos, rot)
    s = np.linspace(0.05, path.length - 0.05, 400)
    delta = 1e-3
    ratio = footprint_ratio(path, s, H, delta)
    expected = radius / (radius + H) if convex else radius / (radius - H)
    # the tolerance from the spline's own errors: its radius off the circle (e_p) and its gun
    # axis off the radius (e_a) move the TCP by e_p and the footprint by e_p + h e_a at each
    # end of the central difference's chord, 2 delta long
    fine = np.linspace(s[0] - delta, s[-1] + delta, 4000)
    p, r = path.pose(fine)
    e_p = np.abs(np.linalg.norm(p[:, :2], axis=1) - tcp_radius).max()
    radial = p / np.linalg.norm(p, axis=1, keepdims=True)
    z = r.as_matrix()[:, :, 2]
    e_a = np.arccos(np.clip(np.abs((z * radial).sum(axis=1)), -1.0, 1.0)).max()
    tol = 2.0 * (e_p + (e_p + H * e_a)) / (2.0 * delta) * max(expected, 1.0) + 1e-9
    assert tol < 1e-3  # the check can tell R / (R + h) from anything 0.1 % off
    np.testing.assert_allclose(ratio, expected, rtol=0.0, atol=tol)


def test_the_film_across_a_stroke_round_a_cylinder_goes_as_one_over_the_footprint_speed():
    """The film model's answer: the film integrated across the stroke (along the cylinder's
    axis) at mid-stroke is total_flux / (v R / (R + h)), not total_flux / v."""
    radius, v, dt = 0.6, 0.5, 0.0005  # 0.25 mm per sample
    spray = SprayPattern(fan_width=0.25, standoff=H, fan_depth=0.08)
    tcp_radius = radius + H
    reach = 3.0 * spray.half_depth / radius  # the fan's depth well past the point, both ways
    angles = np.arange(-reach, reach, v * dt / tcp_radius)
    pos, rot = _arc_poses(radius, tcp_radius, angles)
    mats = rot.as_matrix()
    z = np.arange(-1.5 * spray.half_width, 1.5 * spray.half_width, 0.0005)
    points = np.column_stack([np.full_like(z, radius), np.zeros_like(z), z])  # at angle 0
    normals = np.tile([1.0, 0.0, 0.0], (len(z), 1))
    on = np.ones(len(angles), dtype=bool)
    film = deposit_naive(spray, pos, mats[:, :, 2], mats[:, :, 0], on, dt, points, normals)
    across = float(np.sum(0.5 * (film[1:] + film[:-1]) * np.diff(z)))  # [µm m]
    footprint = spray.total_flux / (v * radius / (radius + H))
    assert across == pytest.approx(footprint, rel=0.01)
    assert abs(across / (spray.total_flux / v) - 1.0) > 0.2  # the TCP's speed is not it


def test_on_a_flat_panel_the_cap_is_the_painting_speed():
    job = load_job(ROOT / "jobs" / "panel.yaml")
    prog = program_path(job.raster_path(), job.approach)
    profile = surface_speed_profile(prog, job.brush.standoff)
    np.testing.assert_allclose(profile.ratio, 1.0, rtol=0.0, atol=1e-6)
    speed = job.limits.speed
    s = np.linspace(0.0, prog.path.length, 5000)
    np.testing.assert_allclose(profile.cap(speed)(s), speed, rtol=1e-6, atol=0.0)


def test_the_cap_follows_the_curvature_where_it_changes_along_a_stroke():
    """Two arcs, convex radius 0.5 m then 1.5 m, tangent where they meet: the cap on the
    flatter arc is (0.5 / 0.7) / (1.5 / 1.7) of the painting speed, 1 on the rounder one (the
    reference: below it lies less than a tenth of the length)."""
    r1, r2, speed = 0.5, 1.5, 0.8
    a1 = np.arange(0.0, 0.5, 0.004 / (r1 + H))
    pos1, rot1 = _arc_poses(r1, r1 + H, a1)
    # the second arc goes on from the first one's end, its centre on the same radius
    end = a1[-1] + 0.004 / (r1 + H)
    c2 = np.array([np.cos(end), np.sin(end), 0.0]) * (r1 - r2)
    a2 = end + np.arange(0.0, 0.3, 0.004 / (r2 + H))
    pos2, rot2 = _arc_poses(r2, r2 + H, a2, c2)
    path = CartesianPath(np.vstack([pos1, pos2]), Rotation.concatenate([rot1, rot2]))
    prog = _program_path(path, [[0.0, path.length]])
    profile = surface_speed_profile(prog, H, SurfaceSpeed(reference=0.1))
    cap = profile.cap(speed)
    s_join = (r1 + H) * end
    on1 = np.linspace(0.05, s_join - 0.05, 50)
    on2 = np.linspace(s_join + 0.05, path.length - 0.05, 50)
    flat = (r1 / (r1 + H)) / (r2 / (r2 + H))
    np.testing.assert_allclose(cap(on1), speed, rtol=1e-3)
    np.testing.assert_allclose(cap(on2), speed * flat, rtol=1e-3)
    assert flat < 0.85  # the two differ by far more than the tolerance


def test_the_settings_are_checked():
    with pytest.raises(ScenarioError):
        SurfaceSpeed(reference=1.0)
    with pytest.raises(ScenarioError):
        SurfaceSpeed(step=0.0)


def test_on_the_hood_the_footprint_runs_evenly_while_the_tcp_does_not(tmp_path):
    """The hood's curvature changes along each stroke: planned with a spec, the TCP speed
    follows the surface so that the footprint (where the gun axis meets the mesh) runs at
    one speed, the paint speed times the reference ratio, wherever the robot holds the cap;
    every limit holds. The footprint's speed is measured from outside: forward kinematics of
    the written joints (pinocchio), the gun axis cast as a ray on the generated mesh, the hit
    points' finite differences at the output period; even within 1 % (the TCP's own speed
    changes by 7 %)."""
    job = yaml.safe_load((ROOT / "tests" / "data" / "parts" / "hood.yaml").read_text())
    for key in ("overlap", "target_thickness_um"):
        job["brush"].pop(key, None)
    job["spec"] = {"thickness_um": 30, "tolerance": 0.10, "coverage": 0.90}
    mesh = gp.PARTS["hood"]()
    (tmp_path / "hood.stl").write_bytes(mesh.export(file_type="stl"))
    (tmp_path / "hood.yaml").write_text(yaml.safe_dump(job))
    loaded = load_job(tmp_path / "hood.yaml")
    result = paint(loaded, with_film=False)
    program = result.program
    profile = program.surface_speed
    assert profile is not None
    assert program.check.ok()
    tr = program.trajectory
    on = program.gun > 0
    set_speed = program.set_speed()
    held = on & (np.abs(tr.v - set_speed) <= 1e-3 * set_speed)  # where the robot holds it
    assert held.sum() > 0.5 * on.sum()
    # from outside: pairs of consecutive held samples, evenly thinned
    pair = np.flatnonzero(held[:-1] & held[1:])
    k = pair[np.linspace(0, len(pair) - 1, min(600, len(pair))).astype(int)]
    both = np.r_[k, k + 1]
    tip, rot = _fk(loaded.robot, tr.q[both])
    axis = rot[:, :, 2]
    dist, face = _ray_hits(mesh, tip, axis, H)
    hit = tip + np.where(face >= 0, dist, np.nan)[:, None] * axis
    dt = float(tr.t[1] - tr.t[0])
    n = len(k)
    ok = (face[:n] >= 0) & (face[n:] >= 0)
    assert ok.mean() > 0.75  # on the part (the rest: painted past its outline, 16 %)
    foot = np.linalg.norm(hit[n:] - hit[:n], axis=1)[ok] / dt
    tcp = np.linalg.norm(tip[n:] - tip[:n], axis=1)[ok] / dt
    assert np.ptp(tcp) / tcp.max() > 0.05  # the TCP's speed changes ...
    assert np.ptp(foot) / foot.max() < 0.01, np.ptp(foot) / foot.max()  # ... the footprint's not
    # ... and runs at the paint speed times the reference ratio (the printed "held at")
    paint_speed = loaded.limits.speed
    assert np.median(foot) / paint_speed == pytest.approx(profile.reference, rel=0.005)
    summary = program.summary()
    assert summary.gun_on_at_speed > 0.8  # planned speed changes are no slow-downs
