"""Generated parts painted through the CLI, checked from the written CSV (issue 17).

Each part of ``tools/gen_parts.py`` is written to a temporary folder beside its job
(``tests/data/parts/<name>.yaml``) and painted by ``sprayplan paint``; the CSV is then
checked from outside (``paint_checks``: FK of the written joints through pinocchio, finite
differences, rays on the generated mesh). Bad meshes must be refused in one line, exit 2,
nothing written, within 10 s.

The default suite runs the panel with a hole, the ragged panel and the closed box (the
flat cases), the bad meshes and a job listing two surfaces (about 40 s in all); every part
runs with ``SPRAYPLAN_PARTS=all``.
A part that does not meet the acceptance figures yet (see ``bench/parts.py`` for where
each stands) goes into ``NOT_YET``, marked ``xfail`` with the reason; none is there now.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sprayplan.cli import main
from sprayplan.painting.job import load_job

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import gen_parts as gp  # noqa: E402
from paint_checks import _fk, part_figures, read_csv  # noqa: E402

JOBS = ROOT / "tests" / "data" / "parts"
ALL = os.environ.get("SPRAYPLAN_PARTS") == "all"

SINGLY = ("cylinder_vertical", "cylinder_horizontal", "panel_hole", "panel_ragged", "closed_box")
DEFAULT = ("panel_hole", "panel_ragged", "closed_box")
NOT_YET: dict[str, str] = {}  # part -> why bench/parts.py says it misses the acceptance


def _part(tmp_path: Path, name: str, job_name: str | None = None) -> Path:
    shutil.copy(JOBS / f"{job_name or name}.yaml", tmp_path / f"{name}.yaml")
    (tmp_path / f"{name}.stl").write_bytes(gp.PARTS[name]().export(file_type="stl"))
    return tmp_path / f"{name}.yaml"


GOOD = sorted(k for k in gp.PARTS if not k.startswith("bad_"))


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(
            n,
            marks=[
                *([] if ALL or n in DEFAULT else [pytest.mark.skip("SPRAYPLAN_PARTS=all")]),
                *([pytest.mark.xfail(reason=NOT_YET[n], strict=False)] if n in NOT_YET else []),
            ],
        )
        for n in GOOD
    ],
)
def test_part_is_painted_at_speed_on_the_surface_and_covered(tmp_path, name, capsys):
    job = _part(tmp_path, name)
    out = tmp_path / f"{name}.csv"
    assert main(["paint", str(job), "--out", str(out), "--no-film", "--quiet"]) == 0
    capsys.readouterr()
    loaded = load_job(job)
    fig = part_figures(
        read_csv(out),
        loaded.robot,
        loaded.limits,
        gp.PARTS[name](),
        standoff=loaded.brush.standoff,
        fan_width=loaded.brush.fan_width,
    )
    assert fig.velocity <= 1.0 and fig.acceleration <= 1.0, (fig.velocity, fig.acceleration)
    assert fig.speed <= 1.0 + 1e-6
    assert fig.standoff_p95 <= 1e-3, fig.standoff_p95
    assert fig.angle_p95 <= 3.0, fig.angle_p95
    assert fig.off_part == 0.0
    assert fig.coverage >= 0.98, (fig.coverage, fig.bare)
    assert fig.at_speed >= (0.95 if name in SINGLY else 0.90), fig.at_speed


@pytest.mark.parametrize(
    "name, job_name, words",
    [
        ("bad_alternating_winding", None, None),  # repaired: painted
        ("bad_mobius", None, "normals"),
        ("bad_plate_mm", None, "is it in millimetres?"),
        ("closed_box", "bad_closed_box", "view_direction"),
    ],
)
def test_bad_mesh_is_named_in_one_line(tmp_path, name, job_name, words, capsys):
    if job_name is not None:  # the closed box without its view_direction
        text = (JOBS / "closed_box.yaml").read_text()
        (tmp_path / f"{name}.yaml").write_text(
            "\n".join(ln for ln in text.splitlines() if "view_direction" not in ln) + "\n"
        )
        (tmp_path / f"{name}.stl").write_bytes(gp.PARTS[name]().export(file_type="stl"))
        job = tmp_path / f"{name}.yaml"
    else:
        job = _part(tmp_path, name)
    out = tmp_path / "out.csv"
    t0 = time.perf_counter()
    code = main(["paint", str(job), "--out", str(out), "--no-film", "--quiet"])
    err = capsys.readouterr().err.strip()
    if words is None:
        assert code == 0 and out.is_file()
        return
    assert time.perf_counter() - t0 < 10.0
    assert code == 2 and not out.exists()
    assert len(err.splitlines()) == 1 and words in err, err


def test_millimetres_with_units_are_read(tmp_path, capsys):
    job = _part(tmp_path, "bad_plate_mm")
    mesh = "  mesh: bad_plate_mm.stl"
    text = job.read_text().replace(mesh, mesh + "\n  units: mm")
    job.write_text(text)
    # 90 x 60 mm in metres: now the fan (0.25 m) is wider than the plate, and says so
    assert main(["paint", str(job), "--no-film", "--quiet"]) == 2
    assert "fan" in capsys.readouterr().err


def test_several_surfaces_are_painted_in_the_listed_order_each_with_its_raster(tmp_path, capsys):
    # the outside corner's left leg as a mesh, then a panel beside it with its own raster
    (tmp_path / "leg.stl").write_bytes(
        gp.panel_hole(width=0.5, height=0.5, hole=0.0, center=(2.0, -0.3, 1.3)).export(
            file_type="stl"
        )
    )
    text = (
        (JOBS / "l_outside.yaml")
        .read_text()
        .replace(
            "part:\n  mesh: l_outside.stl",
            "part:\n  - mesh: leg.stl\n  - panel: {center: [2.0, 0.35, 1.3], normal: [-1, 0, 0],"
            " up: [0, 0, 1], width: 0.4, height: 0.5}\n    raster: {direction: vertical}",
        )
    )
    job = tmp_path / "two.yaml"
    job.write_text(text)
    out = tmp_path / "two.csv"
    assert main(["paint", str(job), "--out", str(out), "--no-film", "--quiet"]) == 0
    capsys.readouterr()
    loaded = load_job(job)
    assert loaded.surfaces is not None and len(loaded.surfaces.surfaces) == 2
    prog = read_csv(out)
    tip, rot = _fk(loaded.robot, prog.q[prog.gun.astype(bool)])
    # the mesh first (y < 0), then the panel (y > 0.15): one switch, never back
    side = tip[:, 1] > 0.05
    assert side[0] == False and side[-1] == True  # noqa: E712
    assert np.count_nonzero(np.diff(side.astype(int)) != 0) == 1
    # on the panel the strokes are vertical: the fan axis (across them) is horizontal
    assert np.all(np.abs(rot[side][:, 2, 0]) < 0.05)
