"""Collision-free programs (issue 19), checked from the files ``sprayplan paint`` writes.

The check here is the test's own: a pinocchio ``GeometryModel`` built from the URDF's
``<collision>`` shapes and the job's part (a thin box behind a panel, the door's mesh as a
BVH), coal distances on every written sample and coal collisions (the clearance as coal's
security margin) on four configurations evenly between each two consecutive samples (the
straight joint motion between them). Pairs checked: every robot shape against the part, the
floor and the job's obstacles, and every pair of robot shapes the package's collision model
checks (read from its pair list: by name, in the test's own geometry), link_4 to link_6
included. While the gun paints, the nozzle is held to the standoff from the part: its
collision cylinder reaches past the gun tip by its own length (FK here), so it comes within
the standoff less that length of the part, never closer than 0.25 mm below (the README's
standoff tolerance); the gun's body keeps the clearance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh
import yaml

from sprayplan.cli import main
from sprayplan.painting.job import load_job
from sprayplan.painting.motion.clearance import collision_model

ROOT = Path(__file__).resolve().parents[2]
JOBS = ROOT / "jobs"
URDF = ROOT / "src" / "sprayplan" / "kinematics" / "robots" / "painter6.urdf"
GUN = ("link_6_2", "link_6_3")  # painter6's gun body and nozzle, on link_6
NOZZLE = "link_6_3"
SUBSTEPS = 4  # configurations checked between two consecutive written samples
STANDOFF_TOL = 0.25e-3  # m, the README's: "the door's standoff within 0.25 mm"


def _paint(tmp_path: Path, job: Path, *extra: str) -> tuple[int, Path]:
    out = tmp_path / f"{job.stem}.csv"
    code = main(["paint", str(job), "--out", str(out), "--no-film", "--quiet", *extra])
    return code, out


def _fixed_bodies(job: dict, base: Path) -> list[tuple[str, coal.CollisionGeometry, pin.SE3]]:
    """The part, and the job's obstacles, as (name, shape, placement) in the base frame."""
    bodies = []
    part = job["part"]
    if "panel" in part:
        p = part["panel"]
        n, up = np.array(p["normal"], float), np.array(p["up"], float)
        right = np.cross(up, n)
        R = np.column_stack([right, up, n])
        thick = 0.01  # behind the painted face
        center = np.array(p["center"], float) - n * thick / 2
        bodies.append(("part", coal.Box(p["width"], p["height"], thick), pin.SE3(R, center)))
    elif part["mesh"] == "door.stl":
        # the door is a patch of a cylinder (tools/gen_door.py: radius 1.5 m about a vertical
        # axis 1.5 m behind its apex at (2.0, 0, 1.3), 0.8 m high): the whole solid cylinder
        # holds the patch, so a distance to it is never larger than to the door (stricter)
        axis = pin.SE3(np.eye(3), np.array([3.5, 0.0, 1.3]))
        bodies.append(("part", coal.Cylinder(1.5, 0.8), axis))
    else:
        mesh = trimesh.load(base / part["mesh"], force="mesh")
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(mesh.faces), len(mesh.vertices))
        bvh.addVertices(np.asarray(mesh.vertices, float))
        bvh.addTriangles(np.asarray(mesh.faces, np.int64))
        bvh.endModel()
        bodies.append(("part", bvh, pin.SE3.Identity()))
    for ob in (job.get("cell") or {}).get("obstacles", ()):
        box = ob["box"]
        shape = coal.Box(*box["size"])
        bodies.append((ob["name"], shape, pin.SE3(np.eye(3), np.array(box["center"], float))))
    return bodies


def _code_self_pairs(job_file: Path) -> set[frozenset[str]]:
    """The robot shape pairs the package's collision model checks, by shape name."""
    cm = collision_model(load_job(job_file))
    return {
        frozenset(label.split("/")[1] for label in cm.pair_labels(k))
        for k in range(cm.n_pairs)
        if cm.kinds[k].value == "self"
    }


def _nozzle_overhang(model: pin.Model, geom: pin.GeometryModel) -> float:
    """How far the nozzle's collision cylinder reaches past the gun tip along the gun axis [m]."""
    data, gdata = model.createData(), geom.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata, q)
    tip = data.oMf[model.getFrameId("gun_tip")]
    nozzle = geom.geometryObjects[geom.getGeometryId(NOZZLE)]
    M = gdata.oMg[geom.getGeometryId(NOZZLE)]
    axis = tip.rotation[:, 2]
    assert abs(abs(M.rotation[:, 2] @ axis) - 1.0) < 1e-9  # the cylinder lies along it
    along = np.sign(M.rotation[:, 2] @ axis) * M.rotation[:, 2]
    end = M.translation + nozzle.geometry.halfLength * along
    return float((end - tip.translation) @ axis)


#: Exact distances are computed where coal finds a pair within this [m]; farther pairs are
#: reported as ``inf`` (they keep any clearance up to it).
SCREEN = 0.08


@dataclass(frozen=True)
class Clearances:
    """What the test's own coal check found.

    Attributes:
        least: (shape a, shape b) -> least distance over the written samples [m] (``inf``:
            never within :data:`SCREEN`); the gun's shapes against the part apart while
            painting, as ``(a, "part while painting")``.
        worst: (shape a, shape b) -> index of the sample where ``least`` is.
        between: (shape a, shape b, index k) of the pairs too close on the motion from
            sample k to k + 1, at one of the :data:`SUBSTEPS` configurations in between.
        self_pairs: the robot shape pairs checked, by name.
        painting_nominal: the nozzle's distance to the part while painting at the standoff
            (the standoff less the nozzle's overhang past the tip) [m].
        t: (n,) the samples' times [s].
        stroke: (n,) the samples' stroke column.
        close: (n,) samples where some pair keeps less than it must.
        standoff_tol: how far below the standoff the gun may come while painting [m].
    """

    least: dict[tuple[str, str], float]
    worst: dict[tuple[str, str], int]
    between: set[tuple[str, str, int]]
    self_pairs: set[frozenset[str]]
    painting_nominal: float
    t: np.ndarray
    stroke: np.ndarray
    close: np.ndarray
    standoff_tol: float = STANDOFF_TOL

    @property
    def painting_floor(self) -> float:
        """Least gun-to-part distance kept while painting [m]."""
        return self.painting_nominal - self.standoff_tol


def _margins(geom: pin.GeometryModel, margins: np.ndarray) -> pin.GeometryData:
    """Geometry data whose collision requests have these security margins [m], one a pair."""
    gdata = geom.createData()
    for r, m in zip(gdata.collisionRequests, margins, strict=True):
        r.security_margin = float(m)
        r.enable_contact = False
        r.num_max_contacts = 1
    return gdata


def least_clearances(
    job_file: Path,
    csv: Path,
    clearance: float = 0.02,
    substeps: int = SUBSTEPS,
    standoff_tol: float = STANDOFF_TOL,
) -> Clearances:
    """The test's own coal check of a written program (see the module's docstring)."""
    job = yaml.safe_load(job_file.read_text())
    model = pin.buildModelFromUrdf(str(URDF))
    geom = pin.buildGeomFromUrdf(model, str(URDF), pin.GeometryType.COLLISION)
    n_robot = geom.ngeoms
    nominal = job["brush"]["standoff"] - _nozzle_overhang(model, geom)
    for name, shape, M in _fixed_bodies(job, job_file.parent):
        geom.addGeometryObject(pin.GeometryObject(name, 0, M, shape))
    names = [g.name for g in geom.geometryObjects]
    ids = {n: i for i, n in enumerate(names)}
    self_pairs = _code_self_pairs(job_file)
    assert frozenset(("link_4_1", "link_6_2")) in self_pairs  # the README's closest pair
    pairs = [(a, b) for a in range(n_robot) for b in range(n_robot, geom.ngeoms)]
    pairs += sorted(tuple(sorted(ids[n] for n in pair)) for pair in self_pairs)
    for a, b in pairs:
        geom.addCollisionPair(pin.CollisionPair(a, b))
    n_pairs = len(pairs)
    gun_part = np.array([names[b] == "part" and names[a] in GUN for a, b in pairs])
    data = model.createData()
    table = np.genfromtxt(csv, delimiter=",", names=True)
    q = np.column_stack([table[f"q_{j}"] for j in model.names[1:]])
    gun_on = table["gun"] > 0.5

    # at the samples: exact distances (coal) of the pairs coal finds within SCREEN; the gun's
    # shapes against the part while painting, exact at every gun-on sample
    screen_off = _margins(geom, np.full(n_pairs, SCREEN))
    screen_on = _margins(geom, np.where(gun_part, 0.0, SCREEN))
    gp = np.flatnonzero(gun_part)
    D = np.full((len(q), n_pairs), np.inf)  # gun off, or not a gun-part pair
    D_on = np.full((len(q), n_pairs), np.inf)  # gun-part pairs while painting
    for k in range(len(q)):
        g = screen_on if gun_on[k] else screen_off
        if pin.computeCollisions(model, data, geom, g, q[k], False):
            for p, r in enumerate(g.collisionResults):
                if r.isCollision():
                    D[k, p] = pin.computeDistance(geom, g, p).min_distance
        if gun_on[k]:  # the placements are those of q[k]
            for p in gp:
                D_on[k, p] = pin.computeDistance(geom, g, int(p)).min_distance
                D[k, p] = np.inf  # not gun off
    least: dict[tuple[str, str], float] = {}
    worst: dict[tuple[str, str], int] = {}
    for p, (a, b) in enumerate(pairs):
        columns = [((names[a], names[b]), D[:, p])]
        if gun_part[p]:
            columns.append(((names[a], "part while painting"), D_on[:, p]))
        for key, col in columns:
            i = int(np.argmin(col))
            least[key], worst[key] = float(col[i]), i

    # between the samples: coal collisions with the clearance as the security margin (the
    # gun's shapes against the part: the painting floor where the gun is on at both ends)
    off = _margins(geom, np.full(n_pairs, clearance))
    nozzle = np.array([names[a] == NOZZLE and names[b] == "part" for a, b in pairs])
    on = _margins(geom, np.where(nozzle, nominal - standoff_tol, clearance))
    between: set[tuple[str, str, int]] = set()
    frac = np.arange(1, substeps + 1) / (substeps + 1)
    for k in range(len(q) - 1):
        g = on if gun_on[k] and gun_on[k + 1] else off
        for x in q[k] + frac[:, None] * (q[k + 1] - q[k]):
            if pin.computeCollisions(model, data, geom, g, x, False):
                for p, r in enumerate(g.collisionResults):
                    if r.isCollision():
                        between.add((names[pairs[p][0]], names[pairs[p][1]], k))
    floor = np.where(nozzle, nominal - standoff_tol, clearance)
    close = (D < clearance).any(axis=1) | (D_on < floor).any(axis=1)
    return Clearances(
        least,
        worst,
        between,
        self_pairs,
        nominal,
        table["t"],
        table["stroke"].astype(int),
        close,
        standoff_tol,
    )


def assert_clear(found: Clearances, clearance: float) -> None:
    assert not found.between, f"too close between samples: {sorted(found.between)[:5]}"
    for (a, b), d in found.least.items():
        need = found.painting_floor if (a, b) == (NOZZLE, "part while painting") else clearance
        assert d >= need, f"{a} and {b} come {d * 1000:.1f} mm apart ({need * 1000:.2f} mm kept)"


def _readme_closest() -> tuple[float, str, str, float]:
    """The README's panel run: ``clearance: collision free; least 43.2 mm: A to B at t = T s``."""
    line = next(
        ln
        for ln in (ROOT / "README.md").read_text().splitlines()
        if ln.startswith("clearance: collision free; least ")
    )
    least = float(line.split("least ")[1].split(" mm")[0])
    a, b = line.split(" mm: ")[1].split(" at t = ")[0].split(" to ")
    t = float(line.split(" at t = ")[1].split(" s")[0])
    return least, a.split("/")[1], b.split("/")[1], t


@pytest.mark.parametrize("name", ["panel", "door"])
def test_shipped_jobs_are_collision_free_on_every_written_sample_and_between(tmp_path, name):
    job = JOBS / f"{name}.yaml"
    code, csv = _paint(tmp_path, job)
    assert code == 0
    found = least_clearances(job, csv)
    assert any(b == "part" for _, b in found.least)  # the part was among the checked bodies
    assert_clear(found, 0.02)
    # while painting the nozzle is at the standoff: down to it, not merely clear of the part
    standoff = yaml.safe_load(job.read_text())["brush"]["standoff"]
    painting = found.least[(NOZZLE, "part while painting")]
    assert abs(painting - found.painting_nominal) <= STANDOFF_TOL, painting
    assert 0.9 * standoff < found.painting_nominal < standoff
    self_least = {k: d for k, d in found.least.items() if frozenset(k) in found.self_pairs}
    pair, d = min(self_least.items(), key=lambda kv: kv[1])
    assert d == min(found.least.values())  # the closest of all is two of the robot's links
    if name == "panel":  # the README's figure, as printed: least, the two shapes, the time
        least_mm, a, b, t = _readme_closest()
        assert set(pair) == {a, b}
        assert abs(d * 1e3 - least_mm) <= 0.05, (d, least_mm)
        assert abs(found.t[found.worst[pair]] - t) <= 0.0005 + 1e-9, (found.t[found.worst[pair]], t)


def test_the_old_home_through_the_panel_is_refused_naming_the_bodies(tmp_path, capsys):
    job = yaml.safe_load((JOBS / "panel.yaml").read_text())
    job["home_q_deg"] = [0, 30, 0, -40, 60, -40]  # the gun tip 93 mm behind the panel's face
    path = tmp_path / "old_home.yaml"
    path.write_text(yaml.safe_dump(job))
    code, csv = _paint(tmp_path, path)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and not csv.exists()
    assert len(err) == 1 and "home_q_deg" in err[0] and "link_6" in err[0] and "part" in err[0]


def test_a_home_folding_the_gun_into_the_arm_is_a_self_collision(tmp_path, capsys):
    job = yaml.safe_load((JOBS / "panel.yaml").read_text())
    job["home_q_deg"] = [0, 0, 0, 30, 57, 180]  # the gun folded back onto the wrist housing
    path = tmp_path / "folded.yaml"
    path.write_text(yaml.safe_dump(job))
    code, csv = _paint(tmp_path, path)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and not csv.exists()
    assert len(err) == 1 and "home_q_deg" in err[0]
    assert "link_4" in err[0] and "link_6" in err[0]


def _with_cell(tmp_path: Path, name: str, cell: dict) -> Path:
    job = yaml.safe_load((JOBS / "panel.yaml").read_text())
    job["cell"] = cell
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(job))
    return path


def test_a_beam_over_the_approach_is_gone_round_and_kept_clear(tmp_path):
    beam = {"box": {"center": [1.72, 0.55, 2.05], "size": [0.12, 0.12, 0.3]}, "name": "beam"}
    path = _with_cell(tmp_path, "beam", {"clearance": 0.02, "obstacles": [beam]})
    js = tmp_path / "beam.json"
    code, csv = _paint(tmp_path, path, "--json", str(js))
    assert code == 0
    doc = yaml.safe_load(js.read_text())
    assert doc["collision_free"] is True and doc["rerouted_moves"] >= 1
    found = least_clearances(path, csv)
    assert_clear(found, 0.02)
    assert min(d for (_, b), d in found.least.items() if b == "beam") >= 0.02
    # the straight move it replaces would have hit the beam: without it, the same job is
    # shorter and its approach passes closer than the clearance
    plain_js = tmp_path / "plain.json"
    code, plain_csv = _paint(tmp_path, JOBS / "panel.yaml", "--json", str(plain_js))
    plain = yaml.safe_load(plain_js.read_text())
    assert doc["cycle_time_s"] > plain["cycle_time_s"]
    plain = least_clearances(path, plain_csv, substeps=0)  # the plain program, the beam's cell
    assert min(d for (_, b), d in plain.least.items() if b == "beam") < 0.02


#: A 60 mm fixture just past the panel's edge, between strokes 2 and 3: in the raster's U-turn.
FIXTURE = {"box": {"center": [1.8, 1.32, 1.55], "size": [0.06, 0.06, 0.06]}, "name": "fixture"}
#: A 40 mm clamp in front of the panel on stroke 2's line, where the gun paints.
CLAMP = {"box": {"center": [1.74, 0.9, 1.609], "size": [0.04, 0.04, 0.04]}, "name": "clamp"}


def test_a_fixture_in_a_u_turn_is_gone_round_by_moving_the_turn(tmp_path):
    path = _with_cell(tmp_path, "fixture", {"obstacles": [FIXTURE]})
    js = tmp_path / "fixture.json"
    code, csv = _paint(tmp_path, path, "--json", str(js))
    assert code == 0
    assert_clear(least_clearances(path, csv), 0.02)  # every pair, between samples too
    moved = yaml.safe_load(js.read_text())["turns_replanned"]
    assert [lift > 0 for lift in moved["lift_m"]] == [i == 1 for i in range(7)]  # 2 -> 3
    # the raster's own turn runs into it: the shipped panel's program, in the fixture's cell
    _, plain_csv = _paint(tmp_path, JOBS / "panel.yaml")
    plain = least_clearances(path, plain_csv, substeps=0)
    hits = {k: d for k, d in plain.least.items() if k[1] == "fixture" and d < 0.02}
    assert hits and min(hits.values()) < 0.0
    (a, _), _ = min(hits.items(), key=lambda kv: kv[1])
    table = np.genfromtxt(plain_csv, delimiter=",", names=True)
    on = table["gun"] > 0.5
    i = plain.worst[(a, "fixture")]
    assert not on[i] and plain.stroke[:i][on[:i]].max() == 2  # after stroke 2's paint
    # and the strokes are painted where they were: the same gun-on TCP lines
    moved = np.genfromtxt(csv, delimiter=",", names=True)
    for n in range(1, 9):
        a_on = on & (table["stroke"] == n)
        b_on = (moved["gun"] > 0.5) & (moved["stroke"] == n)
        for c in ("x", "z"):
            np.testing.assert_allclose(moved[c][b_on], table[c][a_on].mean(), atol=1e-4)
        ends = [table["y"][a_on].min(), table["y"][a_on].max()]
        got = [moved["y"][b_on].min(), moved["y"][b_on].max()]
        step = np.abs(np.diff(table["y"][a_on])).max()
        np.testing.assert_allclose(got, ends, atol=step)  # within a sample


def test_a_clamp_on_a_stroke_is_refused_naming_the_stroke_and_the_clamp(tmp_path, capsys):
    path = _with_cell(tmp_path, "clamp", {"obstacles": [CLAMP]})
    code, csv = _paint(tmp_path, path)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and not csv.exists()
    assert len(err) == 1 and "clamp" in err[0] and "on stroke 2" in err[0], err
    # the clamp is really hit: the same program, written anyway, by the test's own coal
    named = float(err[0].split("clamp ")[1].split(" mm apart")[0])
    code, csv = _paint(tmp_path, path, "--allow-violations")
    capsys.readouterr()
    assert code == 0 and csv.exists()
    found = least_clearances(path, csv, substeps=0)
    hits = {k: d for k, d in found.least.items() if k[1] == "clamp" and d < 0.02}
    assert hits and all(a in GUN for a, _ in hits)  # the gun runs into it
    (a, _), d = min(hits.items(), key=lambda kv: kv[1])
    assert d < 0.0 and abs(d * 1e3 - named) <= 0.05 + 1e-6, (d, named)  # into it, as named
    i = found.worst[(a, "clamp")]
    assert found.stroke[i] == 2  # on the stroke the message names
    # and the check between samples sees what samples step over: around the contact, the same
    # program with every sample too close left out is clear at its samples, not between them
    close = found.close
    first, last = i, i
    while first > 0 and close[first - 1]:
        first -= 1
    while last + 1 < len(close) and close[last + 1]:
        last += 1
    rows = np.r_[first - 20 : first, last + 1 : last + 21]
    assert not close[rows].any()
    lines = csv.read_text().splitlines()
    sparse = tmp_path / "sparse.csv"
    sparse.write_text("\n".join([lines[0], *(lines[1 + r] for r in rows)]) + "\n")
    gapped = least_clearances(path, sparse)
    assert not gapped.close.any()
    stepped_over = {(a, b) for a, b, _ in gapped.between if b == "clamp"}
    assert stepped_over and stepped_over <= set(hits)


def test_the_view_draws_the_obstacles_and_the_closest_approach(tmp_path):
    from sprayplan.analysis.view import build_view_figure
    from sprayplan.painting.job import load_job
    from sprayplan.painting.motion.clearance import closest_points, collision_model, obstacle_meshes

    beam = {"box": {"center": [1.72, 0.55, 2.05], "size": [0.12, 0.12, 0.3]}, "name": "beam"}
    job = load_job(_with_cell(tmp_path, "beam", {"obstacles": [beam]}))
    meshes = obstacle_meshes(job.cell)
    assert [m[0] for m in meshes] == ["beam"]
    lo, hi = meshes[0][1].min(axis=0), meshes[0][1].max(axis=0)
    np.testing.assert_allclose(lo, [1.66, 0.49, 1.90], atol=1e-12)
    np.testing.assert_allclose(hi, [1.78, 0.61, 2.20], atol=1e-12)
    # the nearest points of the gun nozzle and the beam at home, and their distance
    cm = collision_model(job)
    home = job.home_q
    a, b, label = closest_points(cm, home, "link_6/link_6_3", "beam")
    k = next(i for i in range(cm.n_pairs) if cm.pair_labels(i) == ("link_6/link_6_3", "beam"))
    assert np.linalg.norm(a - b) == pytest.approx(cm.padded_distances(home, np.array([k]))[0])
    assert "beam" in label
    q = np.tile(home, (3, 1))
    fig = build_view_figure(
        job.robot, np.array([0.0, 0.1, 0.2]), q, obstacles=meshes, closest=(a, b, label)
    )
    names = [tr.get("name") for tr in fig["data"]]
    assert "beam" in names and "closest approach" in names
    seg = fig["data"][names.index("closest approach")]
    np.testing.assert_allclose([seg["x"][0], seg["y"][0], seg["z"][0]], a, atol=1e-6)


def test_a_batch_refuses_the_colliding_job_and_writes_the_others(tmp_path, capsys):
    bad = _with_cell(tmp_path, "clamp", {"obstacles": [CLAMP]})
    out = tmp_path / "batch"
    # in this process (the outcome is the executor's to pass on, tested in tests/batch)
    args = ["batch", str(bad), str(JOBS / "panel.yaml"), "--out-dir", str(out), "--workers", "1"]
    code = main([*args, "--quiet"])
    printed = capsys.readouterr().out
    assert code == 1
    assert not (out / "clamp.csv").exists() and (out / "panel.csv").exists()
    assert "clearance missed, nothing written" in printed and "clamp" in printed


def test_a_bracket_at_the_first_clearance_point_says_no_re_route_can_exist(tmp_path, capsys):
    # the path's first pose (the clearance point before stroke 1): the gun tip at
    # (1.575, 1.2, 1.7125); a 40 mm bracket 2 mm in front of it, within the 20 mm clearance
    tip = np.array([1.575, 1.2, 1.7125])
    center = tip + [0.002 + 0.02, 0.0, 0.0]
    bracket = {"box": {"center": center.tolist(), "size": [0.04] * 3}, "name": "bracket"}
    path = _with_cell(tmp_path, "bracket", {"clearance": 0.02, "obstacles": [bracket]})
    code, csv = _paint(tmp_path, path)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and not csv.exists()
    assert len(err) == 1, err
    msg = err[0]
    assert "clearance point before the first stroke" in msg and "bracket" in msg, msg
    assert "no re-route of the approach can exist" in msg and "retract" not in msg, msg
    # the TCP the message names is the path's first pose, and the bracket is that close to it
    named = np.array([float(x) for x in msg.split("TCP at (")[1].split(")")[0].split(",")])
    np.testing.assert_allclose(named, tip, atol=1e-3)
    lo = center - 0.02
    gap = np.linalg.norm(np.maximum(lo - named, 0) + np.maximum(named - (center + 0.02), 0))
    assert gap < 0.02
