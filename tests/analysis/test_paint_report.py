"""The paint report folder, and the film of a written program recomputed from its CSV.

``sprayplan paint jobs/panel.yaml`` runs once for the module, writing the CSV, the JSON, the
film map and the report; ``sprayplan film`` then reads the CSV back.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sprayplan.cli import main

JOBS = Path(__file__).parents[2] / "jobs"
FIGURES = ("strokes.png", "speed.png", "joints.png", "film.png", "film_section.png")
FILM_KEYS = (
    "film_mean_um",
    "film_std_um",
    "film_cv",
    "film_min_um",
    "film_max_um",
    "film_within_10pct",
)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@dataclass
class Outputs:
    folder: Path
    csv: Path
    json: dict
    map: Path
    report: Path


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> Outputs:
    folder = tmp_path_factory.mktemp("paint")
    csv, js, npz, report = (folder / n for n in ("out.csv", "out.json", "map.npz", "report"))
    args = ["paint", str(JOBS / "panel.yaml"), "--out", str(csv), "--json", str(js)]
    assert main([*args, "--map", str(npz), "--report", str(report), "--quiet"]) == 0
    return Outputs(folder, csv, json.loads(js.read_text()), npz, report)


def _references(html: str) -> list[str]:
    return re.findall(r"""(?:src|href)\s*=\s*['"]([^'"]+)['"]""", html)


def test_report_references_only_files_in_the_folder(outputs: Outputs):
    html = (outputs.report / "report.html").read_text(encoding="utf-8")
    refs = _references(html)
    assert set(refs) == {*FIGURES, "view.html"}
    for ref in refs:
        assert "/" not in ref and "\\" not in ref, ref  # beside report.html, nothing outside
        assert (outputs.report / ref).is_file(), ref
    assert sorted(p.name for p in outputs.report.iterdir()) == sorted(
        ["report.html", "view.html", *FIGURES]
    )


def test_report_needs_no_network(outputs: Outputs):
    html = (outputs.report / "report.html").read_text(encoding="utf-8")
    assert not re.search(r"https?://", html)


@pytest.mark.parametrize("name", FIGURES)
def test_report_figures_are_real_pngs(outputs: Outputs, name: str):
    data = (outputs.report / name).read_bytes()
    assert data.startswith(PNG_MAGIC)
    assert len(data) > 10_000, f"{name} is {len(data)} bytes"


def test_report_shows_the_summary_figures(outputs: Outputs):
    html = (outputs.report / "report.html").read_text(encoding="utf-8")
    js = outputs.json
    assert f"{js['cycle_time_s']:.3f}" in html
    assert f"{js['painted_length_m']:.3f}" in html
    assert f"{js['film_mean_um']:.2f}" in html


def test_film_map_matches_the_json(outputs: Outputs):
    with np.load(outputs.map) as data:
        film, weights = data["film_um"], data["weights"]
        assert data["points"].shape == (len(film), 3)
    js = outputs.json
    assert float(np.sum(weights * film) / np.sum(weights)) == pytest.approx(
        js["film_mean_um"], rel=1e-12
    )
    assert float(film.min()) == js["film_min_um"] and float(film.max()) == js["film_max_um"]


def test_film_recomputed_from_the_csv_matches_the_paint_command(outputs: Outputs, capsys):
    """``sprayplan film`` recomputes the film from the CSV's q and gun columns by FK."""
    js = outputs.folder / "film.json"
    assert main(["film", str(outputs.csv), str(JOBS / "panel.yaml"), "--json", str(js)]) == 0
    capsys.readouterr()
    film = json.loads(js.read_text())
    for key in FILM_KEYS:
        assert film[key] == pytest.approx(outputs.json[key], rel=1e-9, abs=0), key


def test_film_of_a_csv_without_paint_differs(outputs: Outputs, capsys):
    """The film command follows the gun column: with the gun off for the later half, less film."""
    lines = outputs.csv.read_text().splitlines()
    header = lines[0].split(",")
    gun = header.index("gun")
    half = len(lines) // 2
    cut = [lines[0]]
    for k, line in enumerate(lines[1:], start=1):
        cells = line.split(",")
        if k > half:
            cells[gun] = "0"
        cut.append(",".join(cells))
    csv = outputs.folder / "half.csv"
    csv.write_text("\n".join(cut) + "\n")
    js = outputs.folder / "half.json"
    assert main(["film", str(csv), str(JOBS / "panel.yaml"), "--json", str(js)]) == 0
    capsys.readouterr()
    film = json.loads(js.read_text())
    assert film["film_mean_um"] < 0.8 * outputs.json["film_mean_um"]
    assert film["film_min_um"] == 0.0
