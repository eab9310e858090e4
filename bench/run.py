"""Benchmarks of the planner against TOPP-RA, in one process: `.venv/bin/python bench/run.py`.

Every figure is a median over repeated runs (5, or 2 with --quick), measured in this process
and this run, and reported as a ratio to TOPP-RA wherever a target is one. The table is printed
and saved to bench/results.json (with the raw times and the versions). BLAS runs on one thread
(``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS`` set to 1 before NumPy is
imported, here and in the subprocesses): with several threads TOPP-RA's solve doubled under load.

What is measured (targets from the issue):

* full ``plan()`` of the paper's experiment, IK included, against TOPP-RA's solve alone on the
  same joint samples and grid: <= 0.5, with the compiled kernels loaded (a process that plans
  more than one path: ``IKBackend.AUTO`` loads the IK kernel once it pays, and the kernels of
  the arc length and the stages after it, :mod:`sprayplan.kernels.compiled`, once those pay too);
  the same with pinocchio's IK and the NumPy stages, what a single plan in a fresh process
  runs, for reference;
* the planner's stages after IK (``plan_joint_path``) against TOPP-RA's solve: <= 0.1, with
  the compiled stages (the NumPy stages for reference). Both agree within the kernels'
  contract (:mod:`sprayplan.kernels`; ``tests/kernels/test_plan_kernel.py``);
* IK time per sample (``solve_path``, compiled kernel: <= 2 us; pinocchio for reference) and
  Newton iterations per sample;
* the whole ``sprayplan plan`` command on the paper's scenario, one process each (median of 3),
  as shipped (one plan: pinocchio's IK, NumPy stages, numba never imported); and a process
  doing the same work with the IK backend given, AUTO and the kernels forced (their cache
  warm): what loading numba would cost a single plan;
* what loading the stage kernels costs a process where numba runs already (the compiled IK):
  the load-time check and the first plan's extra time, in a fresh process (the figure behind
  ``sprayplan.kernels.compiled.AMORTISED_SAMPLES``);
* look-ahead cycle time / TOPP-RA's: <= 1.03, with every limit holding on the dense output;
* look-ahead peak jerk / TOPP-RA's (finite differences at the output rate): <= 0.15;
* scaling: the raster repeated to 1x, 4x and 16x its length; exponent of planning time
  against samples: <= 1.05.

TOPP-RA's solve is ``timings["toppra_solve"]`` of :func:`sprayplan.planning.baselines.plan_toppra`:
its interpolator, constraint evaluation and reachability passes (``toppra_setup`` +
``toppra_parameterize``), not our conversion to time nor the output; the parameterization alone
is listed as well, for reference.

The repeated raster: copies of the 17 waypoints joined by a return stroke on the -y side
(x = 2.0, y = -0.9 .. -0.95, z = 0.85 .. 1.35, reachable). Traversing the waypoints forward and
reversed alternately, the other way of repeating, makes the sequence a palindrome about each
junction, so the interpolating spline has a cusp there (|B'(u)| = 0, an exact reversal): the IK
bisects at every cusp (IK time per sample x2.5 at 16x on a prototype) and the benchmark would
measure the cusps instead of the length.
"""

from __future__ import annotations

import os

BLAS_THREADS = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
os.environ.update(BLAS_THREADS)  # before NumPy is imported

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from datetime import datetime, timezone  # noqa: E402
from importlib import metadata  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from sprayplan.kinematics.ik import IKBackend, solve_path  # noqa: E402
from sprayplan.kinematics.path import CartesianPath  # noqa: E402
from sprayplan.kinematics.robot import Robot  # noqa: E402
from sprayplan.planning.baselines import plan_toppra  # noqa: E402
from sprayplan.planning.limits import Limits  # noqa: E402
from sprayplan.planning.planner import plan, plan_joint_path  # noqa: E402
from sprayplan.planning.results import PlannerSettings  # noqa: E402

SCENARIO = ROOT / "scenarios" / "paper_experiment.yaml"
RESULTS = ROOT / "bench" / "results.json"
RETURN_STROKE = np.array([[2.0, -0.9, 0.85], [2.0, -0.95, 1.1], [2.0, -0.9, 1.35]])
SCALES = (1, 4, 16)
LIMIT_TOLERANCE = 1e-6  # relative: a ratio up to 1 + 1e-6 counts as holding (FK round-off)
COMMAND_RUNS = 3
STAGES = ("sampling", "ik", "limits", "passes", "space_filter", "time", "output", "check")
# one process doing what `sprayplan plan SCENARIO --out CSV --quiet` does, with the IK backend
# given (as the CLI has no option for it): load, plan, write the CSV, print the summary
ONE_PLAN = """
import dataclasses, sys
from sprayplan.export.csv import write_csv
from sprayplan.kinematics.ik import IKBackend
from sprayplan.scenario import plan_scenario
from sprayplan.scenario import load_scenario
scenario = load_scenario(sys.argv[1])
ik = dataclasses.replace(scenario.settings.ik, backend=IKBackend(sys.argv[3]))
scenario = dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, ik=ik))
plan = plan_scenario(scenario)
write_csv(plan.trajectory, sys.argv[2])
print(plan.table())
"""


def load_paper():
    """(robot, waypoints (17, 3), rotations, limits, settings, seed_q) of the paper scenario."""
    doc = yaml.safe_load(SCENARIO.read_text())
    robot = Robot.builtin(doc["robot"])
    wps = doc["path"]["waypoints"]
    P = np.array([w["xyz"] for w in wps], dtype=float)
    rpy = np.array([w["rpy_deg"] for w in wps], dtype=float)
    limits = Limits.for_robot(
        robot, doc["limits"]["speed"], np.radians(doc["limits"]["joint_acceleration_deg"])
    )
    settings = PlannerSettings(sample_time=doc["sample_time"], output_dt=doc["output_dt"])
    return robot, P, rpy, limits, settings, np.radians(doc["seed_q_deg"])


def repeated_raster(P: np.ndarray, rpy: np.ndarray, copies: int) -> CartesianPath:
    """The raster ``copies`` times, each copy joined to the next by the return stroke."""
    pts, angles = [P], [rpy]
    for _ in range(copies - 1):
        pts += [RETURN_STROKE, P]
        angles += [np.repeat(rpy[:1], len(RETURN_STROKE), axis=0), rpy]
    rots = Rotation.from_euler("xyz", np.vstack(angles), degrees=True)
    return CartesianPath(np.vstack(pts), rots)


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def median(xs):
    return float(statistics.median(xs))


def version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "?"


def with_backend(settings: PlannerSettings, backend: IKBackend) -> PlannerSettings:
    return dataclasses.replace(settings, ik=dataclasses.replace(settings.ik, backend=backend))


def command_seconds(backend: IKBackend | None, runs: int = COMMAND_RUNS) -> list[float]:
    """Wall times of whole processes planning the paper's scenario [s].

    ``None``: the ``sprayplan plan`` command as shipped; else :data:`ONE_PLAN` with that IK
    backend.
    """
    out = ROOT / "bench" / ".command.csv"
    if backend is None:
        sprayplan = Path(sys.executable).with_name("sprayplan")
        cmd = [str(sprayplan), "plan", str(SCENARIO), "--out", str(out), "--quiet"]
    else:
        cmd = [sys.executable, "-c", ONE_PLAN, str(SCENARIO), str(out), backend.value]
    env = dict(os.environ, **BLAS_THREADS)
    times = []
    try:
        for _ in range(runs):
            start = time.perf_counter()
            subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, check=True)
            times.append(time.perf_counter() - start)
    finally:
        out.unlink(missing_ok=True)
    return times


# a fresh process where numba runs (the compiled IK has solved the path): the stage kernels'
# load-time check, then two plans with every kernel; prints the check's time and the two plans'
KERNEL_LOAD = """
import dataclasses, sys, time
from sprayplan.kernels import compiled
from sprayplan.kinematics.ik import IKBackend, IKSettings, solve_path
from sprayplan.planning.planner import plan
from sprayplan.scenario import load_scenario
scenario = load_scenario(sys.argv[1])
robot, path, limits, seed = scenario.robot, scenario.path, scenario.limits, scenario.seed_q
ik = IKSettings(backend=IKBackend.COMPILED)
solve_path(robot, path, path.sample(limits.speed * scenario.settings.sample_time), seed, ik)
settings = dataclasses.replace(scenario.settings, ik=ik)
times = [time.perf_counter()]
compiled.load()
times.append(time.perf_counter())
for _ in range(2):
    plan(robot, path, limits, settings, seed)
    times.append(time.perf_counter())
print(*(b - a for a, b in zip(times, times[1:])))
"""


def kernel_load_seconds(runs: int = COMMAND_RUNS) -> tuple[float, float]:
    """(load-time check, first plan's extra time) of the stage kernels [s], medians of fresh
    processes where numba runs already."""
    env = dict(os.environ, **BLAS_THREADS)
    checks, extras = [], []
    for _ in range(runs):
        done = subprocess.run(
            [sys.executable, "-c", KERNEL_LOAD, str(SCENARIO)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        check, first, second = map(float, done.stdout.split())
        checks.append(check)
        extras.append(first - second)
    return median(checks), median(extras)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 repeats instead of 5")
    ap.add_argument("--repeats", type=int, default=None, help="override the repeat count")
    ap.add_argument("--out", type=Path, default=RESULTS, help="results file (JSON)")
    args = ap.parse_args(argv)
    repeats = args.repeats or (2 if args.quick else 5)

    robot, P, rpy, limits, settings, seed = load_paper()
    path = repeated_raster(P, rpy, 1)
    log = print
    compiled = with_backend(settings, IKBackend.COMPILED)
    pinocchio = with_backend(settings, IKBackend.PINOCCHIO)

    # warm-up: imports, caches, first-call costs, and the kernels (loaded from their cache)
    start = time.perf_counter()
    warm = plan(robot, path, limits, compiled, seed)
    t_first_compiled = time.perf_counter() - start
    plan(robot, path, limits, pinocchio, seed)
    plan_toppra(robot, path, limits, settings, joint_path=warm.joint_path)

    t_plan, t_plan_p, t_stages, t_stages_np, t_ik, t_ik_p, t_toppra, t_param, iters = (
        [] for _ in range(9)
    )
    stage_ms = {"compiled": {k: [] for k in STAGES}, "pinocchio": {k: [] for k in STAGES}}
    log(f"paper experiment: {repeats} repeats ...")
    for _ in range(repeats):
        full, dt = timed(lambda: plan(robot, path, limits, compiled, seed))
        t_plan.append(dt)
        full_p, dt = timed(lambda: plan(robot, path, limits, pinocchio, seed))
        t_plan_p.append(dt)
        for name, result in (("compiled", full), ("pinocchio", full_p)):
            for k in STAGES:
                stage_ms[name][k].append(1e3 * result.timings.get(k, 0.0))
        jp = full.joint_path
        _, dt = timed(lambda jp=jp: plan_joint_path(robot, path, jp, limits, compiled))
        t_stages.append(dt)
        _, dt = timed(lambda jp=jp: plan_joint_path(robot, path, jp, limits, pinocchio))
        t_stages_np.append(dt)
        samples = path.sample(limits.speed * settings.sample_time)
        jp_ik, dt = timed(lambda sm=samples: solve_path(robot, path, sm, seed, compiled.ik))
        t_ik.append(dt / len(samples))
        iters.append(float(np.mean(jp_ik.iterations)))
        _, dt = timed(lambda sm=samples: solve_path(robot, path, sm, seed, pinocchio.ik))
        t_ik_p.append(dt / len(samples))
        top = plan_toppra(robot, path, limits, settings, joint_path=jp)
        t_toppra.append(top.timings["toppra_solve"])
        t_param.append(top.timings["toppra_parameterize"])

    look = full
    n_samples = len(look.joint_path.s)
    d_look, d_top = look.trajectory.duration, top.trajectory.duration
    jerk_look = float(np.max(np.abs(look.trajectory.qddd)))
    jerk_top = float(np.max(np.abs(top.trajectory.qddd)))
    worst = look.check.worst
    holds = look.check.ok(LIMIT_TOLERANCE)

    scaling = []
    for k in SCALES:
        big = repeated_raster(P, rpy, k)
        times, plan_k = [], None
        reps = repeats
        log(f"scaling {k:2d}x: {big.length:.1f} m, {reps} repeats ...")
        for _ in range(reps):
            plan_k, dt = timed(lambda b=big: plan(robot, b, limits, compiled, seed))
            times.append(dt)
        m = len(plan_k.joint_path.s)
        scaling.append(
            {
                "copies": k,
                "length_m": big.length,
                "samples": m,
                "plan_s": median(times),
                "plan_us_per_sample": 1e6 * median(times) / m,
                "ik_us_per_sample": 1e6 * plan_k.timings["ik"] / m,
                "refinements": plan_k.refinements,
                "limits_hold": plan_k.check.ok(LIMIT_TOLERANCE),
                "runs_s": times,
            }
        )
    logn = np.log([s["samples"] for s in scaling])
    logt = np.log([s["plan_s"] for s in scaling])
    exponent = float(np.polyfit(logn, logt, 1)[0])

    log(f"whole command: {COMMAND_RUNS} processes each ...")
    cmd_shipped = command_seconds(None)
    cmd_auto = command_seconds(IKBackend.AUTO)
    cmd_forced = command_seconds(IKBackend.COMPILED)
    log(f"stage kernels' load: {COMMAND_RUNS} processes ...")
    load_check, load_first = kernel_load_seconds()

    ratio_full = median(t_plan) / median(t_toppra)
    ratio_full_p = median(t_plan_p) / median(t_toppra)
    ratio_stages = median(t_stages) / median(t_toppra)
    ratio_stages_np = median(t_stages_np) / median(t_toppra)
    ik_us = 1e6 * median(t_ik)
    rows = [
        ("plan() incl. IK / TOPP-RA solve", ratio_full, "<= 0.5", ratio_full <= 0.5),
        ("plan stages after IK / TOPP-RA solve", ratio_stages, "<= 0.1", ratio_stages <= 0.1),
        ("IK time per sample [us]", ik_us, "<= 2", ik_us <= 2),
        ("IK iterations per sample", median(iters), "-", None),
        (
            "look-ahead / TOPP-RA cycle time",
            d_look / d_top,
            "<= 1.03, limits hold",
            d_look / d_top <= 1.03 and holds,
        ),
        ("look-ahead worst limit ratio", worst, f"<= 1 (+{LIMIT_TOLERANCE:g})", None),
        (
            "look-ahead / TOPP-RA peak jerk",
            jerk_look / jerk_top,
            "<= 0.15",
            jerk_look / jerk_top <= 0.15,
        ),
        ("scaling exponent (time vs samples)", exponent, "<= 1.05", exponent <= 1.05),
    ]
    info = [
        ("plan() incl. IK [ms]", 1e3 * median(t_plan)),
        ("plan() incl. IK, pinocchio IK [ms]", 1e3 * median(t_plan_p)),
        ("plan() pinocchio IK / TOPP-RA solve", ratio_full_p),
        ("plan stages after IK [ms]", 1e3 * median(t_stages)),
        ("plan stages after IK, NumPy stages [ms]", 1e3 * median(t_stages_np)),
        ("plan stages, NumPy stages / TOPP-RA solve", ratio_stages_np),
        ("TOPP-RA solve [ms]", 1e3 * median(t_toppra)),
        ("TOPP-RA parameterization alone [ms]", 1e3 * median(t_param)),
        ("plan() / TOPP-RA parameterization alone", median(t_plan) / median(t_param)),
        ("IK time per sample, pinocchio [us]", 1e6 * median(t_ik_p)),
        ("first plan() with the kernels, cache load or compile [s]", t_first_compiled),
        ("stage kernels' load-time check, numba running [ms]", 1e3 * load_check),
        ("first plan's extra time loading them [ms]", 1e3 * load_first),
        ("`sprayplan plan` process, as shipped [s]", median(cmd_shipped)),
        ("one-plan process, IK AUTO (pinocchio) [s]", median(cmd_auto)),
        ("one-plan process, every kernel forced [s]", median(cmd_forced)),
        ("look-ahead cycle time [s]", d_look),
        ("TOPP-RA cycle time [s]", d_top),
        ("look-ahead peak jerk [rad/s^3]", jerk_look),
        ("TOPP-RA peak jerk [rad/s^3]", jerk_top),
        ("samples (paper experiment)", float(n_samples)),
    ]
    stage_table = {
        name: {k: statistics.median(v) for k, v in per.items()} for name, per in stage_ms.items()
    }

    width = max(len(r[0]) for r in rows + info)
    print()
    print(f"{'benchmark':<{width}}  {'measured':>11}  {'target':<22} met")
    print("-" * (width + 40))
    for name, value, target, met in rows:
        flag = "-" if met is None else ("yes" if met else "NO")
        shown = f"{value:.9f}" if "worst limit" in name else f"{value:.4g}"
        print(f"{name:<{width}}  {shown:>11}  {target:<22} {flag}")
    print()
    for name, value in info:
        print(f"{name:<{width}}  {value:>10.4g}")
    print()
    print(f"{'plan() stage [ms], median':<28} {'compiled':>12} {'pinocchio, NumPy':>17}")
    for k in (*STAGES, "total"):
        c, p = (
            (sum(stage_table[n].values()) if k == "total" else stage_table[n][k])
            for n in ("compiled", "pinocchio")
        )
        print(f"{k:<28} {c:>12.2f} {p:>17.2f}")
    print()
    head = ("scale", "samples", "plan s", "us/sample", "IK us/sample", "refinements")
    print(f"{head[0]:>5} {head[1]:>8} {head[2]:>8} {head[3]:>10} {head[4]:>13} {head[5]}")
    for s in scaling:
        print(
            f"{s['copies']:>4}x {s['samples']:>8d} {s['plan_s']:>8.3f} "
            f"{s['plan_us_per_sample']:>10.1f} {s['ik_us_per_sample']:>13.1f} "
            f"{s['refinements']:>11d}"
        )
    scored = [r for r in rows if r[3] is not None]
    met = [r[0] for r in scored if r[3]]
    print()
    print(f"targets met: {len(met)}/{len(scored)}" + (f" ({'; '.join(met)})" if met else ""))
    missed = [r[0] for r in scored if not r[3]]
    if missed:
        print(f"targets missed: {'; '.join(missed)}")

    results = {
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "repeats": repeats,
        "environment": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "numpy": version("numpy"),
            "scipy": version("scipy"),
            "pin": version("pin"),
            "toppra": version("toppra"),
            "numba": version("numba"),
            "blas_threads": BLAS_THREADS,
        },
        "targets": [{"name": n, "measured": v, "target": t, "met": m} for n, v, t, m in rows],
        "info": {n: v for n, v in info},
        "scaling": scaling,
        "stages_ms": stage_table,
        "raw_s": {
            "plan": t_plan,
            "plan_pinocchio_ik": t_plan_p,
            "plan_stages": t_stages,
            "plan_stages_numpy": t_stages_np,
            "ik_per_sample": t_ik,
            "ik_per_sample_pinocchio": t_ik_p,
            "toppra_solve": t_toppra,
            "toppra_parameterize": t_param,
            "command_shipped": cmd_shipped,
            "one_plan_auto": cmd_auto,
            "one_plan_kernel_forced": cmd_forced,
            "stage_kernels_check": load_check,
            "stage_kernels_first_plan_extra": load_first,
        },
        "look_ahead_check": {
            "joint_velocity": look.check.joint_velocity.tolist(),
            "joint_acceleration": look.check.joint_acceleration.tolist(),
            "speed": look.check.speed,
        },
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"saved {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
