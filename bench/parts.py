"""Generated parts painted end to end: planning time, samples, gun-on at speed, coverage.

For each part of ``tools/gen_parts.py`` (the job in ``tests/data/parts/<name>.yaml``), the
mesh is written to a temporary folder beside its job, ``sprayplan paint`` runs in a child
process (under a 4 GB address-space limit and a time-out, so that a runaway part cannot
take the machine), and the written CSV is checked from outside
(``tests/painting/paint_checks.py``: FK of the joints, finite differences, rays on the mesh).
Then the door job (``jobs/door.yaml``) for its planning time.

    python bench/parts.py [--only dome dish ...] [--json bench/parts.json]

Measured (2 shared cores; ``bench/parts.json``), issue 17: before -> after the gun's turn
rate carried through the turns, the approach and retract blends taking the run-ons' poses
over, and the gun switched on and off where its axis meets the part:

    part                 exit    at speed %     standoff p95 mm  angle p95 deg  cover %
    cylinder_vertical    0       96.1 -> 99.7   0.69             0.68           100.0
    cylinder_horizontal  2 -> 0     - -> 98.7   0.69             0.69           100.0
    dome                 0       92.6 -> 98.5   0.46             0.72 -> 0.71   100.0
    dish                 0       98.0 -> 99.7   0.24             0.56            99.9, off 0.4 -> 0
    saddle               0       99.3 -> 99.9   0.48             0.57           100.0
    hood                 0       95.1 -> 99.5   0.46             0.53 -> 0.54    99.8
    l_outside, l_inside  0      100.0 -> 100.0  0.00             0.00           100.0
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
sys.path.insert(0, str(ROOT / "tests"))
import gen_parts as gp  # noqa: E402
from support.paint_checks import part_figures, read_csv  # noqa: E402

JOBS = ROOT / "tests" / "data" / "parts"
_MEMORY = 4 << 30  # bytes of address space for a child
_TIMEOUT = 300.0  # s


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (_MEMORY, _MEMORY))


def run_part(name: str, folder: Path, timeout: float = _TIMEOUT) -> dict:
    """Paint part ``name`` in ``folder``; its figures (and the exit code, the error line)."""
    job = folder / f"{name}.yaml"
    shutil.copy(JOBS / f"{name}.yaml", job)
    mesh = gp.PARTS[name]()
    (folder / f"{name}.stl").write_bytes(mesh.export(file_type="stl"))
    out, doc = folder / f"{name}.csv", folder / f"{name}.json"
    cmd = [sys.executable, "-m", "sprayplan.cli", "paint", str(job), "--out", str(out)]
    cmd += ["--json", str(doc), "--no-film", "--quiet", "--timings"]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, preexec_fn=_limit_memory
        )
        code, err = proc.returncode, proc.stderr.strip().splitlines()
    except subprocess.TimeoutExpired:
        code, err = None, [f"timed out after {timeout:g} s"]
    row: dict = {"part": name, "exit": code, "wall_s": time.perf_counter() - t0}
    row["error"] = err[-1] if err else ""
    if doc.is_file():
        summary = json.loads(doc.read_text())
        row["planning_s"] = sum(v for k, v in summary.get("timings_s", {}).items() if ":" not in k)
        row["strokes"] = summary.get("strokes")
        row["samples"] = summary.get("samples")
        row["direction"] = summary.get("direction")
        row["coverage_planned"] = summary.get("coverage")
    if out.is_file() and code in (0, 3):
        from sprayplan.painting.job import load_job

        loaded = load_job(job)
        fig = part_figures(
            read_csv(out),
            loaded.robot,
            loaded.limits,
            mesh,
            standoff=loaded.brush.standoff,
            fan_width=loaded.brush.fan_width,
        )
        row.update(
            at_speed=fig.at_speed,
            standoff_p95_mm=1e3 * fig.standoff_p95,
            angle_p95_deg=fig.angle_p95,
            off_part=fig.off_part,
            coverage=fig.coverage,
            velocity=fig.velocity,
            acceleration=fig.acceleration,
            speed=fig.speed,
        )
    return row


def _door() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        doc = Path(tmp) / "door.json"
        cmd = [sys.executable, "-m", "sprayplan.cli", "paint", str(ROOT / "jobs" / "door.yaml")]
        cmd += ["--json", str(doc), "--no-film", "--quiet", "--timings"]
        subprocess.run(cmd, capture_output=True, timeout=_TIMEOUT, preexec_fn=_limit_memory)
        timings = json.loads(doc.read_text())["timings_s"]
    return {"part": "door", "planning_s": sum(v for k, v in timings.items() if ":" not in k)}


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def table(rows: list[dict]) -> str:
    """The rows as a plain-text table."""
    head = (
        f"{'part':<24}{'exit':>5}{'plan s':>8}{'strokes':>8}{'at speed':>9}"
        f"{'standoff':>9}{'angle':>7}{'off':>6}{'cover':>7}{'acc':>6}  direction / error"
    )
    lines = [head, f"{'':<24}{'':>5}{'':>8}{'':>8}{'%':>9}{'p95 mm':>9}{'p95':>7}{'%':>6}{'%':>7}"]
    for r in rows:
        pct = {k: None if r.get(k) is None else 100 * r[k] for k in ("at_speed", "off_part")}
        cover = None if r.get("coverage") is None else 100 * r["coverage"]
        lines.append(
            f"{r['part']:<24}{_fmt(r.get('exit'), 'd'):>5}{_fmt(r.get('planning_s'), '.2f'):>8}"
            f"{_fmt(r.get('strokes'), 'd'):>8}{_fmt(pct['at_speed'], '.1f'):>9}"
            f"{_fmt(r.get('standoff_p95_mm'), '.2f'):>9}{_fmt(r.get('angle_p95_deg'), '.2f'):>7}"
            f"{_fmt(pct['off_part'], '.1f'):>6}{_fmt(cover, '.1f'):>7}"
            f"{_fmt(r.get('acceleration'), '.3f'):>6}  "
            + (r.get("direction") or "")
            + ("" if r.get("exit") == 0 else " " + r.get("error", "")[:90])
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", choices=sorted(gp.PARTS), help="parts to run")
    parser.add_argument("--json", type=Path, help="write the rows as JSON")
    parser.add_argument("--timeout", type=float, default=_TIMEOUT, help="per part [s]")
    parser.add_argument("--no-door", action="store_true", help="skip the door job")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only or gp.PARTS:
            rows.append(run_part(name, Path(tmp), args.timeout))
            print(table(rows[-1:]).splitlines()[-1], flush=True)
    if not args.no_door:
        rows.append(_door())
    print(table(rows))
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=2, default=float) + "\n")


if __name__ == "__main__":
    main()
