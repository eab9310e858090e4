"""The film in the loop (issue 18.3), checked from what ``sprayplan paint`` writes.

A panel whose spec (99.5 % of the area within +-10 %) the stroke layout alone misses at its
along-stroke ends (the gun may not paint past the outline: ``gun.extend: 0``, as where the
part's surroundings must stay clean): the loop slows the gun where the film is thin and keeps a
round only if the share in the band grew. Checked from the CSV and the film map with NumPy
alone: every joint limit by finite differences, the TCP speed by forward kinematics, the share
in band. """

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from sprayplan import Robot
from sprayplan.cli import main

JOBS = Path(__file__).resolve().parents[2] / "jobs"


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tuned")
    job = yaml.safe_load((JOBS / "panel.yaml").read_text())
    job["part"]["panel"].update(width=0.8, height=0.3, center=[2.0, 0.2, 1.5])
    job["spec"]["coverage"] = 0.995
    job["gun"]["extend"] = 0.0  # paint exactly to the outline: its ends are the loop's work
    path = tmp / "small.yaml"
    path.write_text(yaml.safe_dump(job))
    out, js, mp = tmp / "small.csv", tmp / "small.json", tmp / "small.npz"
    args = ["paint", str(path), "--out", str(out), "--json", str(js), "--map", str(mp)]
    code = main([*args, "--quiet", "--allow-violations"])
    return code, job, out, json.loads(js.read_text()), mp


def test_the_loop_raises_the_share_in_band_and_keeps_only_gains(tuned):
    code, job, _, doc, mp = tuned
    assert code == 0
    shares = doc["film_loop_shares"]
    assert len(shares) >= 2, "the layout alone met the spec: the loop was not exercised"
    kept = doc["film_loop_rounds_kept"]
    assert kept >= 1 and all(
        b > a for a, b in zip(shares[:kept], shares[1 : kept + 1], strict=True)
    )
    # the share written is the best one, and it is the film map's own, by NumPy
    with np.load(mp) as data:
        film, w = data["film_um"], data["weights"]
    t, tol = job["spec"]["thickness_um"], job["spec"]["tolerance"]
    band = (film >= t * (1 - tol)) & (film <= t * (1 + tol))
    share = float(w[band].sum() / w.sum())
    assert share == pytest.approx(doc["spec_share"], abs=1e-12)
    assert share == pytest.approx(shares[kept], abs=1e-12) and share >= max(shares) - 1e-12
    # the constant-speed gun on the same path does worse: the gain is the speed profile's
    assert doc["spec_share"] > doc["ideal_spec_share"]


def test_the_tuned_program_holds_every_limit_and_slows_only_where_it_paints(tuned):
    _, job, out, _, _ = tuned
    robot = Robot.builtin("painter6")
    table = np.genfromtxt(out, delimiter=",", names=True)
    q = np.column_stack([table[f"q_{j}"] for j in robot.joint_names])
    dt = float(table["t"][1] - table["t"][0])
    acc = np.abs(np.diff(q, 2, axis=0)).max(axis=0) / dt**2
    assert (acc / math.radians(job["limits"]["joint_acceleration_deg"])).max() <= 1.0
    vel = np.abs(np.diff(q, axis=0)).max(axis=0) / dt
    assert (vel / robot.qd_max).max() <= 1.0
    tcp = robot.fk_positions(q)
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / dt
    on = (table["gun"] > 0.5)[1:] & (table["gun"] > 0.5)[:-1]
    top = job["limits"]["speed"]
    assert speed[on].max() <= top
    # somewhere over the part the gun runs slower than the set speed: the loop's cap
    assert np.quantile(speed[on], 0.05) < 0.97 * top


def test_with_the_guns_flow_given_the_planner_sets_the_speed_for_the_thickness(tmp_path):
    job = yaml.safe_load((JOBS / "panel.yaml").read_text())
    job["brush"]["build_rate_um_s"] = 250.0  # less than the 0.8 m/s raster needs for 30 um
    path = tmp_path / "flow.yaml"
    path.write_text(yaml.safe_dump(job))
    out, js = tmp_path / "flow.csv", tmp_path / "flow.json"
    assert main(["paint", str(path), "--out", str(out), "--json", str(js), "--quiet"]) == 0
    doc = json.loads(js.read_text())
    assert doc["build_rate_um_s"] == 250.0  # the gun's, as given
    assert doc["paint_speed_m_s"] < 0.8 * 0.95  # slower than the fastest allowed
    assert doc["film_mean_um"] == pytest.approx(30.0, rel=0.01)  # re-planned to the mean
    # and the written TCP speed where the gun paints is at most the speed it was planned at
    robot = Robot.builtin("painter6")
    table = np.genfromtxt(out, delimiter=",", names=True)
    q = np.column_stack([table[f"q_{j}"] for j in robot.joint_names])
    dt = float(table["t"][1] - table["t"][0])
    speed = np.linalg.norm(np.diff(robot.fk_positions(q), axis=0), axis=1) / dt
    on = (table["gun"] > 0.5)[1:] & (table["gun"] > 0.5)[:-1]
    assert speed[on].max() <= doc["paint_speed_m_s"]
