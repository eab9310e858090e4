"""Paint to a spec on generated parts: `.venv/bin/python bench/spec.py [--only ...]`.

For the flat panel (``jobs/panel.yaml``), the door (``jobs/door.yaml``) and the generated
cylinder, dome and hood (``tools/gen_parts.py``, jobs in ``tests/data/parts/``), the job is
given the spec 30 um +-10 % on 90 % of the part, its fixed overlap and target removed (the
planner chooses the pitch, the outer strokes and the build rate), and ``sprayplan paint``
runs in a child process. From the written film map, with NumPy: the share of the whole part
in the band, the share of the edge band, the CV inside the margin, the whole part's mean over
the target; from the JSON: the cycle time and the wall time of the whole command.

    python bench/spec.py [--only dome hood ...] [--json bench/spec.json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import gen_parts as gp  # noqa: E402

SPEC = {"thickness_um": 30, "tolerance": 0.10, "coverage": 0.90}
PARTS = {
    "flat": ROOT / "jobs" / "panel.yaml",
    "cylinder": ROOT / "tests" / "data" / "parts" / "cylinder_vertical.yaml",
    "dome": ROOT / "tests" / "data" / "parts" / "dome.yaml",
    "door": ROOT / "jobs" / "door.yaml",
    "hood": ROOT / "tests" / "data" / "parts" / "hood.yaml",
}
GENERATED = {"cylinder": "cylinder_vertical", "dome": "dome", "hood": "hood"}


def run(name: str, folder: Path) -> dict:
    """Paint ``name`` with the spec in ``folder``; its figures."""
    job = yaml.safe_load(PARTS[name].read_text())
    for key in ("overlap", "target_thickness_um"):
        job["brush"].pop(key, None)
    job["spec"] = dict(SPEC)
    if name in GENERATED:
        mesh = gp.PARTS[GENERATED[name]]()
        (folder / f"{name}.stl").write_bytes(mesh.export(file_type="stl"))
        job["part"]["mesh"] = f"{name}.stl"
    elif "mesh" in job["part"]:
        job["part"]["mesh"] = str(PARTS[name].parent / job["part"]["mesh"])
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(job))
    out, doc, mp = (folder / f"{name}{ext}" for ext in (".csv", ".json", ".npz"))
    cmd = [sys.executable, "-m", "sprayplan.cli", "paint", str(path), "--out", str(out)]
    cmd += ["--json", str(doc), "--map", str(mp), "--quiet", "--allow-violations"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    row: dict = {"part": name, "exit": proc.returncode, "wall_s": time.perf_counter() - t0}
    if proc.returncode != 0:
        row["error"] = (proc.stderr.strip().splitlines() or [""])[-1]
        return row
    summary = json.loads(doc.read_text())
    with np.load(mp) as data:
        film, w, inside, edge = data["film_um"], data["weights"], data["interior"], data["edge"]
    t, tol = SPEC["thickness_um"], SPEC["tolerance"]
    band = (film >= t * (1 - tol)) & (film <= t * (1 + tol))
    f_in, w_in = film[inside], w[inside]
    mean_in = np.average(f_in, weights=w_in)
    row.update(
        spec_share=float(w[band].sum() / w.sum()),
        edge_share=float(w[band & edge].sum() / w[edge].sum()) if edge.any() else float("nan"),
        cv=float(np.sqrt(np.average((f_in - mean_in) ** 2, weights=w_in)) / mean_in),
        mean_over_target=float(np.average(film, weights=w) / t),
        cycle_s=summary["cycle_time_s"],
        strokes=summary["strokes"],
        met=bool(summary["spec_met"]),
        loop=summary.get("film_loop_shares"),
    )
    return row


def table(rows: list[dict]) -> str:
    """The rows as text."""
    lines = [
        f"{'part':<10}{'exit':>5}{'spec %':>8}{'edge %':>8}{'CV':>8}{'mean/t':>8}"
        f"{'cycle s':>9}{'wall s':>8}{'strokes':>8}  met"
    ]
    for r in rows:
        if r["exit"] != 0:
            lines.append(f"{r['part']:<10}{r['exit']:>5}  {r.get('error', '')[:100]}")
            continue
        lines.append(
            f"{r['part']:<10}{r['exit']:>5}{100 * r['spec_share']:>8.1f}"
            f"{100 * r['edge_share']:>8.1f}{r['cv']:>8.4f}{r['mean_over_target']:>8.3f}"
            f"{r['cycle_s']:>9.2f}{r['wall_s']:>8.2f}{r['strokes']:>8d}  "
            f"{'yes' if r['met'] else 'NO'}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", choices=sorted(PARTS), help="parts to run")
    parser.add_argument("--json", type=Path, help="write the rows as JSON")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only or PARTS:
            rows.append(run(name, Path(tmp)))
            print(table(rows[-1:]).splitlines()[-1], flush=True)
    print(table(rows))
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
