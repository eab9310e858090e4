"""Turns planned for the wrist (issue 28, item 2).

With ``raster.direction: horizontal`` the horizontal cylinder (R 0.5 m) was refused in its
turn from stroke 3 to stroke 4; its lowest stroke cannot be reached with the fan one way
round, and is with the fan the other way (the same spray: the double-beta fan is symmetric).
:func:`~sprayplan.painting.motion.turns.plan_turns` rolls the gun through the turn to it.
The default suite checks the turn planner on that raster (the painted poses unchanged up to
the fan's sign, the turns clear of the singularity); with ``SPRAYPLAN_SLOW=1`` the cylinder
is painted through the CLI and every joint limit checked from the CSV by finite
differences.

The inside 120 deg corner's turns (and its run-in and run-out) run on past the fold, where
the wrist met the other leg: with the job's collision model :func:`plan_turns` moves such a
turn away from the part. The default suite checks what a lift does to the raster (the
painted poses and their spans' lengths unchanged, the later strokes' spans moved along by
what the turn grew, the path still smooth where it joins the strokes); with
``SPRAYPLAN_SLOW=1`` the corner is painted horizontally and every limit checked from the
CSV. The two sphere caps cannot be painted with horizontal strokes by painter6 (in the
middle of their lowest row no configuration puts the gun on the normal with the fan
vertical, either way round: a bounded least-squares search from 60 seeds a fan sign gets
no nearer than 0.93 mm / 0.09 deg on the R 0.8 m cap); they must be refused naming that
stroke and the pose, not a turn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from support.paint_checks import read_csv

from sprayplan.cli import main
from sprayplan.errors import IKError
from sprayplan.kinematics.ik import solve_path
from sprayplan.painting.job import load_job
from sprayplan.painting.motion import turns
from sprayplan.painting.motion.program import paint_past, program_path
from sprayplan.painting.motion.turns import SIGMA_TURN, plan_turns
from sprayplan.painting.part.kinds import Panel
from sprayplan.painting.settings import Brush, GunTiming, Raster
from sprayplan.painting.toolpath.raster import lay_raster
from tools import gen_parts as gp

ROOT = Path(__file__).resolve().parents[2]


JOBS = ROOT / "tests" / "data" / "parts"

#: name -> (generator, its job in tests/data/parts, spec or None)
PARTS = {
    "cylinder_r05": (lambda: gp.cylinder_horizontal(radius=0.5), "cylinder_horizontal", None),
    "l_inside": (gp.l_inside, "l_inside", None),
    "cap_r08": (lambda: gp.dome(radius=0.8), "dome", None),
    "cap_r10_spec": (
        lambda: gp.dome(radius=1.0),
        "dome",
        {"thickness_um": 30, "tolerance": 0.10, "coverage": 0.90},
    ),
}


def write_job(folder: Path, name: str) -> Path:
    """The part's mesh and its job with horizontal strokes, in ``folder``."""
    make, base, spec = PARTS[name]
    (folder / f"{name}.stl").write_bytes(make().export(file_type="stl"))
    data = yaml.safe_load((JOBS / f"{base}.yaml").read_text())
    data["part"]["mesh"] = f"{name}.stl"
    data["raster"]["direction"] = "horizontal"
    if spec is not None:
        for key in ("overlap", "target_thickness_um"):
            data["brush"].pop(key)
        data["spec"] = spec
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _gun_on(raster, gun) -> np.ndarray:
    past = paint_past(gun, raster)
    s = raster.arc_length
    lo, hi = raster.paint_spans[:, 0] - past[:, 0], raster.paint_spans[:, 1] + past[:, 1]
    return ((s[:, None] >= lo) & (s[:, None] <= hi)).any(axis=1)


def test_the_cylinders_turns_roll_the_gun_clear_of_the_wrist(tmp_path):
    job = load_job(write_job(tmp_path, "cylinder_r05"))
    raster = job.raster_path()
    seed = job.seed_q
    prog = program_path(raster, job.approach)
    with pytest.raises(IKError):  # the raster's own turns: refused
        solve_path(job.robot, prog.path, prog.path.sample(0.005), seed)
    planned, turns = plan_turns(job.robot, raster, job.gun, job.approach, seed)
    assert planned is not raster and np.all(turns.sigma >= SIGMA_TURN), turns
    # where the gun paints, the gun axis is the raster's and the fan lies along the same line
    on = _gun_on(raster, job.gun)
    a, b = raster.rotations[on].as_matrix(), planned.rotations[on].as_matrix()
    assert np.allclose(a[:, :, 2], b[:, :, 2], atol=1e-9)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", a[:, :, 0], b[:, :, 0])), 1.0, atol=1e-9)
    assert np.array_equal(planned.positions, raster.positions)
    # and the IK now follows the whole program path
    whole = program_path(planned, job.approach).path
    jp = solve_path(job.robot, whole, whole.sample(0.005), seed)
    assert np.all((jp.q >= job.robot.q_lower) & (jp.q <= job.robot.q_upper))


def csv_limit_ratios(job, csv: Path) -> dict[str, float]:
    """Worst finite-difference ratio of the CSV's joints to the job's limits."""
    program = read_csv(csv)
    q, lim = program.q, job.limits
    dt = float(np.median(np.diff(program.t)))
    out = {
        "velocity": float((np.abs(np.diff(q, axis=0)) / dt / lim.joint_velocity).max()),
        "acceleration": float(
            (np.abs(np.diff(q, 2, axis=0)) / dt**2 / lim.joint_acceleration).max()
        ),
    }
    lo, hi = job.robot.q_lower, job.robot.q_upper
    out["position"] = float(np.max(np.maximum(q - hi, lo - q) / (hi - lo))) + 1.0
    return out


@pytest.mark.slow
def test_the_cylinder_plans_horizontally_within_every_limit(tmp_path, capsys):
    job_path = write_job(tmp_path, "cylinder_r05")
    out = tmp_path / "out.csv"
    assert main(["paint", str(job_path), "--out", str(out), "--no-film", "--quiet"]) == 0
    capsys.readouterr()
    ratios = csv_limit_ratios(load_job(job_path), out)
    assert all(r <= 1.0 for r in ratios.values()), ratios


def test_a_lifted_turn_keeps_the_strokes_and_moves_the_later_spans_along():
    panel = Panel(center=[2.0, 0.2, 1.35], normal=[-1, 0, 0], up=[0, 0, 1], width=1.2, height=0.6)
    raster = lay_raster(panel, Brush(fan_width=0.25, standoff=0.2, overlap=0.5), Raster())
    gun = GunTiming(on_delay=0.03, off_delay=0.03)
    free = turns._free_stretches(raster, gun)
    n, i, lift = len(raster), 1, 0.1
    w = turns._window(raster, free, i)
    state = turns._State(np.zeros(n), turns.Rotation.identity(n), np.zeros((n, 3)))
    _, lifted_state = turns._apply(raster, w, turns._Shape(lift=lift), state)
    lifted = turns._changed(raster, lifted_state)
    moved = np.linalg.norm(lifted.positions - raster.positions, axis=1)
    # only the free stretch moves, by up to the lift, toward the robot's base
    off = (raster.arc_length > free[i, 0]) & (raster.arc_length < free[i, 1])
    assert moved[~off].max() == 0.0 and moved[off].max() == pytest.approx(lift, abs=1e-12)
    assert np.all(lifted.positions[off, 0] <= raster.positions[off, 0] + 1e-15)
    # arc lengths are the new chords; each span keeps its length; later ones move along
    chords = np.linalg.norm(np.diff(lifted.positions, axis=0), axis=1)
    np.testing.assert_allclose(np.diff(lifted.arc_length), chords, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        np.diff(lifted.paint_spans, axis=1), np.diff(raster.paint_spans, axis=1), atol=1e-9
    )
    grown = lifted.length - raster.length
    assert grown > 1e-3  # the lift is across the turn: it lengthens it at second order
    np.testing.assert_allclose(lifted.paint_spans[: i + 1], raster.paint_spans[: i + 1])
    np.testing.assert_allclose(lifted.paint_spans[i + 1 :], raster.paint_spans[i + 1 :] + grown)
    # the same points paint, at their new arc lengths (but for rounding at a span's ends)
    same = lifted.gun_on(lifted.arc_length) == raster.gun_on(raster.arc_length)
    assert np.count_nonzero(~same) <= 2 * raster.n_strokes
    # C2: the lift's second differences grow from zero where it begins and ends and never
    # step (a kink or a curvature step would jump by a good share of their largest)
    second = np.linalg.norm(np.diff(lifted.positions - raster.positions, 2, axis=0), axis=1)
    edge = np.flatnonzero(off)[[0, -1]]
    assert second[edge[0] - 3] == 0.0 and second[edge[1] + 1] == 0.0
    assert np.abs(np.diff(second)).max() < 0.2 * second.max()


def test_what_was_replanned_is_said_in_one_line_and_in_the_json():
    kept = turns.TurnPlan(np.full(3, 0.2), np.zeros(3), np.zeros(3))
    assert kept.moved() is None
    plan = turns.TurnPlan(np.full(3, 0.2), np.array([0, 30.0, 0]), np.array([0, 0, 0.15]), 0.05)
    line = plan.moved()
    assert "1 of 3 turns turned (up to 30 deg)" in line
    assert "1 of 3 turns moved off the part (up to 0.15 m)" in line
    assert "run-in moved off the part 0.05 m" in line and "run-out" not in line
    doc = plan.to_dict()
    assert doc == {
        "rotation_deg": [0.0, 30.0, 0.0],
        "lift_m": [0.0, 0.0, 0.15],
        "run_in_m": 0.05,
        "run_out_m": 0.0,
    }


@pytest.mark.slow
def test_the_inside_corner_plans_horizontally_within_every_limit(tmp_path, capsys):
    job_path = write_job(tmp_path, "l_inside")
    out, js = tmp_path / "out.csv", tmp_path / "out.json"
    args = ["paint", str(job_path), "--out", str(out), "--json", str(js), "--no-film"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    ratios = csv_limit_ratios(load_job(job_path), out)
    assert all(r <= 1.0 for r in ratios.values()), ratios
    assert "turns re-planned for the arm:" in printed and "moved off the part" in printed
    assert max(yaml.safe_load(js.read_text())["turns_replanned"]["lift_m"]) > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cap_r08", "cap_r10_spec"])
def test_a_part_out_of_reach_is_refused_naming_the_stroke(tmp_path, name, capsys):
    job_path = write_job(tmp_path, name)
    out = tmp_path / "out.csv"
    assert main(["paint", str(job_path), "--out", str(out), "--no-film", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "on stroke" in err and "in the turn" not in err, err
    assert "no configuration found puts the gun on the part's normal there" in err, err
    assert not out.exists()
