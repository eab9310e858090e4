"""The ``sprayplan`` command line.

Commands::

    sprayplan plan SCENARIO [--out traj.csv] [--method NAME] [--json FILE] [--quiet]
    sprayplan compare SCENARIO --report DIR [--quiet]
    sprayplan batch INPUT... --out-dir DIR [--workers N | --scheduler ADDRESS] [--no-film]
    sprayplan sweep INPUT --set KEY=VALUES... --out-dir DIR [--workers N | --scheduler ADDRESS]
    sprayplan export PLANNED.csv (--job JOB | --scenario SCENARIO) --out PROG.script|.mod|.src|.ls
    sprayplan calibrate PROFILE.csv --speed V --standoff H [--along ALONG.csv] [--out brush.yaml]
        [--report DIR]
    sprayplan calibrate READINGS.csv --program PLANNED.csv --job JOB [--out brush.yaml]
    sprayplan robots
    sprayplan robot urdf NAME
    sprayplan --version

Exit codes: 0 success, 1 a job of a batch or sweep failed (the others are written), 2 a user
error (bad scenario, unreachable path, unwritable output; one line ``sprayplan: error: ...``
on stderr) or a usage error, 3 the method's output breaks a limit (nothing written unless
``--allow-violations``), 130 interrupted (Ctrl-C). An output file is only ever replaced by a
complete one: on any error it is left untouched. This module parses arguments and prints; the
work is done by the library. The painting, analysis and viewer modules (trimesh, matplotlib,
plotly) are imported by the commands that use them, so that ``sprayplan plan`` starts as fast
as the planner alone.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np

from ..controller import PROGRAM_FORMATS, PROGRAM_SUFFIXES, plans_under_margin
from ..errors import AcceptanceError, LimitViolation, OutputError, SprayPlanError
from ..export import (
    STDOUT,
    check_output_path,
    check_report_folder,
    format_for,
    read_csv,
    write_output,
    write_trajectory,
)
from ..kinematics.robots import BUILTINS, builtin_names, urdf_text
from ..planning.results import Plan
from ..scenario import load_scenario, plan_scenario, read_robot_argument
from .parser import _parser

if TYPE_CHECKING:  # pragma: no cover (imported where used: the CLI starts fast)
    from ..painting.motion.program import Program

__all__ = ["main"]

_PROG = "sprayplan"


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


class _Progress:
    """``progress(stage, fraction)`` callback reporting to stderr.

    On a terminal, a rich progress bar per stage (stage name, bar, percentage, elapsed
    time); otherwise a line when a stage starts and at every further quarter, so logs stay
    short. ``--quiet`` makes no progress object at all.
    """

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())
        self.stage: str | None = None
        self.shown = -1  # last quarter shown (log)
        self.dirty = False  # tty: a live bar is on screen
        self._bar = None
        self._task = None

    def __call__(self, stage: str, fraction: float) -> None:
        fraction = min(max(fraction, 0.0), 1.0)
        pct = int(100 * fraction + 1e-6)
        new_stage = stage != self.stage
        if new_stage:
            self.stage, self.shown = stage, -1
        if self.tty:
            self._show(stage, fraction, new_stage)
        else:
            quarter = pct // 25
            if quarter != self.shown:
                self.stream.write(f"{_PROG}: {stage} {pct} %\n")
                self.stream.flush()
                self.shown = quarter

    def _show(self, stage: str, fraction: float, new_stage: bool) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        if self._bar is None:
            console = Console(file=self.stream, stderr=self.stream is sys.stderr)
            self._bar = Progress(
                TextColumn(f"{_PROG}: {{task.description:<24}}"),
                BarColumn(),
                TextColumn("{task.percentage:>3.0f} %"),
                TimeElapsedColumn(),
                console=console,
                transient=True,
            )
            self._bar.start()
            self.dirty = True
        if new_stage or self._task is None:
            if self._task is not None:
                self._bar.update(self._task, completed=100)
            self._task = self._bar.add_task(stage, total=100)
        self._bar.update(self._task, completed=100 * fraction)

    def close(self) -> None:
        """Take the live bar off the screen so the next message starts on a fresh line."""
        if self._bar is not None:
            self._bar.stop()
            self._bar, self._task = None, None
        self.dirty = False


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"{_PROG}: warning: {_one_line(message)}", file=sys.stderr)


def _refuse_violation(result: Plan | Program, allow: bool) -> None:
    """Raise :class:`LimitViolation` (exit 3) when the output breaks a limit, unless allowed."""
    violation = result.violation()
    if violation is None:
        return
    if not allow:
        raise violation
    print(f"{_PROG}: warning: written although it breaks a limit: {violation}", file=sys.stderr)


def _refuse_unacceptable(problem: AcceptanceError | None, allow: bool) -> None:
    """Raise ``problem`` (exit 3) unless allowed; then it is a warning."""
    if problem is None:
        return
    if not allow:
        raise problem
    print(
        f"{_PROG}: warning: written although {problem.criterion} is missed: {problem}",
        file=sys.stderr,
    )


def _summary_json(plan: Plan, timings: bool = False, program=None) -> bytes:
    """The plan's ``--json`` figures; the wall times (``timings_s``) only if ``timings``.

    With a controller ``program`` written, its figures under ``controller``.
    """
    sm = plan.summary()
    doc = {
        "method": sm.method,
        "cycle_time_s": sm.duration,
        "length_m": sm.length,
        "samples": sm.samples,
        "output_samples": len(plan.trajectory.t),
        "at_speed": sm.fraction_at_speed,
        "refinements": sm.refinements,
        "worst": sm.worst,
        "worst_joint": sm.worst_joint,
    }
    if timings:
        doc["timings_s"] = sm.timings
    if program is not None:
        doc["controller"] = program.to_dict()
    return _json_bytes(doc)


def _cmd_plan(args: argparse.Namespace, progress: _Progress | None) -> int:
    outputs = _outputs(args, [args.scenario])
    out, js = outputs.get("out"), outputs.get("json")
    fmt, lang = _format(args, out), _language(args, out)
    scenario = load_scenario(args.scenario)
    planned = scenario
    if plans_under_margin(scenario, lang is not None):
        from ..export.controllers.jobs import for_controller

        planned = for_controller(scenario)  # the margin a controller's rounding takes
    plan = plan_scenario(planned, args.method, progress)
    if progress is not None:
        progress.close()
    _refuse_violation(plan, args.allow_violations)
    program = None
    if lang is not None:
        from ..export.controllers.jobs import plan_program

        program = plan_program(scenario, plan.trajectory, out, lang, args.allow_violations)
    elif out is not None:
        write_trajectory(plan.trajectory, out, fmt)
    if js is not None:
        summary = _summary_json(plan, args.timings, program)
        write_output(js, lambda f: f.write(summary))
    if out is not None and str(out) == STDOUT:
        return 0  # the trajectory is the output: no summary mixed into it
    print(plan.table())
    if program is not None:
        _print_program(program, out)
    elif out is not None:
        print(f"\ntrajectory written to {out} ({len(plan.trajectory.t)} samples)")
    return 0


def _cmd_compare(args: argparse.Namespace, progress: _Progress | None) -> int:
    from ..analysis.compare import run_compare
    from ..analysis.film_compare import compare_job, write_job_comparison
    from ..analysis.report import write_report
    from ..painting.job import is_job_file, load_job

    report = Path(args.report)
    check_report_folder(args.report, [args.scenario])
    if is_job_file(args.scenario):
        job_result = compare_job(load_job(args.scenario), progress)
        if progress is not None:
            progress("writing the report", 0.95)
        write_job_comparison(job_result, report)
        if progress is not None:
            progress.close()
        print(job_result.comparison.table())
        print()
        print(job_result.table())
        return 0
    scenario = load_scenario(args.scenario)
    result = run_compare(scenario, progress)
    if progress is not None:
        progress("writing the report", 0.9)
    write_report(result, report)
    if progress is not None:
        progress.close()
    print(result.table())
    return 0


def _json_bytes(doc: object) -> bytes:
    return (json.dumps(doc, indent=2, default=_json_default) + "\n").encode("utf-8")


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON: {type(value).__name__}")


def _map_bytes(film) -> bytes:
    buffer = io.BytesIO()
    np.savez(
        buffer,
        points=film.grid.points,
        normals=film.grid.normals,
        film_um=film.film_um,
        weights=film.grid.weights,
        uv=film.grid.uv,
        interior=np.ones(len(film.film_um), bool) if film.interior is None else film.interior,
        edge=np.zeros(len(film.film_um), bool) if film.edge is None else film.edge,
    )
    return buffer.getvalue()


def _format(args: argparse.Namespace, out: Path | None) -> str | None:
    """The output format, checked before any work (stdout is CSV unless ``--format``).

    ``None`` without an output, and for a controller program (:func:`_language`).
    """
    if out is None or _language(args, out) is not None:
        return None
    if str(out) == STDOUT and args.format is None:
        return "csv"
    return format_for(out, args.format)


def _language(args: argparse.Namespace, out: Path | None) -> str | None:
    """The controller language of the output (``--format`` or its extension), or ``None``."""
    if out is None:
        return None
    fmt = getattr(args, "format", None)
    if fmt is not None:
        return PROGRAM_FORMATS.get(fmt)
    return PROGRAM_SUFFIXES.get(out.suffix.lower())


def _print_program(program, path: Path) -> None:
    print()
    print(program.table())
    print(f"\n{program.report.format} program written to {path}")


def _outputs(args: argparse.Namespace, inputs: list[str]) -> dict[str, Path]:
    """Check every output path of the command before any work is done."""
    out: dict[str, Path] = {}
    for name in ("out", "json", "map"):
        value = getattr(args, name, None)
        if value is not None:
            out[name] = check_output_path(value, inputs)
            for other, path in out.items():
                if other != name and str(path) != STDOUT and str(path) == str(out[name]):
                    raise OutputError(f"--{name} and --{other} name the same file {path}")
    return out


def _cmd_paint(args: argparse.Namespace, progress: _Progress | None) -> int:
    from ..analysis.paint_report import write_paint_report
    from ..painting.job import load_job
    from ..painting.paint import paint

    outputs = _outputs(args, [args.job])
    if args.report is not None:
        check_report_folder(args.report, [args.job])
    fmt, lang = _format(args, outputs.get("out")), _language(args, outputs.get("out"))
    if args.map is not None and args.no_film:
        raise OutputError("--map needs the film; drop --no-film")
    job = load_job(args.job)
    planned = job
    if plans_under_margin(job, lang is not None):
        from ..export.controllers.jobs import for_controller

        planned = for_controller(job)  # the margin a controller's rounding takes
    result = paint(planned, progress, with_film=not args.no_film)
    if progress is not None:
        progress.close()
    program = result.program
    _refuse_violation(program, args.allow_violations)
    _refuse_unacceptable(result.unacceptable(), args.allow_violations)
    written = None
    if lang is not None:
        from ..export.controllers.jobs import paint_program

        written = paint_program(
            job, result, outputs["out"], lang, film=not args.no_film,
            allow_violations=args.allow_violations,
        )  # fmt: skip
    elif "out" in outputs:
        events = [(e.time, e.state) for e in program.trigger]
        write_trajectory(
            program.trajectory,
            outputs["out"],
            fmt,
            extra=program.extra_columns(),
            gun_events=events,
        )
    if "json" in outputs:
        figures = result.to_dict()
        figures.pop("planning_time_s", None)  # a wall time: only with --timings
        if args.timings:
            figures["timings_s"] = dict(program.timings)
        if written is not None:
            figures["controller"] = written.to_dict()
        doc = _json_bytes(figures)
        write_output(outputs["json"], lambda f: f.write(doc))
    if "map" in outputs and result.film is not None:
        data = _map_bytes(result.film)
        write_output(outputs["map"], lambda f: f.write(data))
    if args.report is not None:
        write_paint_report(result, args.report)
    if "out" in outputs and str(outputs["out"]) == STDOUT:
        return 0
    summary = program.summary()
    print(f"job {job.name}: {job.robot.name}, {summary.strokes} strokes")
    print(summary.table())
    if result.tool_path is not None:
        print()
        print(result.tool_path.table())
    print()
    print(result.settings_table())
    if result.film is not None:
        print()
        print(result.film.table())
    if written is not None:
        _print_program(written, outputs["out"])
    for name, path in outputs.items():
        if not (name == "out" and written is not None):
            print(f"\n{name} written to {path}")
    if args.report is not None:
        print(f"\nreport written to {args.report}")
    return 0


def _cmd_film(args: argparse.Namespace, progress: _Progress | None) -> int:
    from ..analysis.paint_report import write_film_report
    from ..painting.job import load_job
    from ..painting.paint import film_for_job

    outputs = _outputs(args, [args.trajectory, args.job])
    if args.report is not None:
        check_report_folder(args.report, [args.trajectory, args.job])
    job = load_job(args.job)
    if args.build_rate is not None:
        import dataclasses

        spray = dataclasses.replace(job.spray, build_rate_um_s=args.build_rate)
        job = dataclasses.replace(job, spray=spray)
    table = read_csv(args.trajectory)
    traj = table.trajectory
    if traj.joint_names != job.robot.joint_names:
        raise OutputError(
            f"{args.trajectory}: its joints ({', '.join(traj.joint_names)}) are not those of "
            f"the job's robot {job.robot.name} ({', '.join(job.robot.joint_names)})"
        )
    if "gun" not in table.extra:
        raise OutputError(f"{args.trajectory} has no gun column: say when paint leaves the gun")
    if progress is not None:
        progress("film", 0.0)
    film = film_for_job(job, traj.q, table.extra["gun"] > 0.5, traj.dt)
    if progress is not None:
        progress.close()
    if "json" in outputs:
        doc = _json_bytes({"trajectory": str(args.trajectory), **film.to_dict()})
        write_output(outputs["json"], lambda f: f.write(doc))
    if "map" in outputs:
        data = _map_bytes(film)
        write_output(outputs["map"], lambda f: f.write(data))
    if args.report is not None:
        write_film_report(job, film, args.report)
    print(film.table())
    return 0


def _cmd_view(args: argparse.Namespace, progress: _Progress | None) -> int:
    from ..analysis.paint_report import grid_mesh
    from ..analysis.view import write_view
    from ..painting.job import load_job
    from ..painting.paint import film_for_job

    inputs = [args.trajectory] + ([args.job] if args.job else [])
    out = check_output_path(args.out, inputs)
    table = read_csv(args.trajectory)
    traj = table.trajectory
    part = film_values = None
    if args.job is not None:
        job = load_job(args.job)
        robot = job.robot
        if "gun" in table.extra:
            film = film_for_job(job, traj.q, table.extra["gun"] > 0.5, traj.dt)
            part_vertices, faces, film_values = grid_mesh(film)
            part = (part_vertices, faces)
    elif args.robot is not None:
        robot = read_robot_argument(args.robot, args.tcp_frame)
    else:
        raise OutputError("view needs --robot NAME|URDF or --job JOB to draw the robot")
    if traj.joint_names != robot.joint_names:
        raise OutputError(
            f"{args.trajectory}: its joints ({', '.join(traj.joint_names)}) are not those of "
            f"robot {robot.name} ({', '.join(robot.joint_names)})"
        )
    gun = table.extra.get("gun")
    write_view(
        robot,
        traj.t,
        traj.q,
        out,
        speed=traj.v,
        gun=gun,
        part=part,
        film=film_values,
        title=f"sprayplan: {Path(args.trajectory).name}",
    )
    print(f"view written to {out}")
    return 0


def _cmd_batch(args: argparse.Namespace) -> int:
    from .. import batch

    film, allow = not args.no_film, args.allow_violations
    if args.command == "sweep":
        overrides = [batch.parse_set(text) for text in args.set]
        tasks = batch.sweep_tasks(
            args.input, overrides, args.out_dir, film=film, allow_violations=allow
        )
    else:
        inputs, notes = batch.expand_inputs(args.inputs)
        for note in notes:
            print(f"{_PROG}: warning: {note}", file=sys.stderr)
        tasks = batch.batch_tasks(inputs, args.out_dir, film=film, allow_violations=allow)
    done: list[batch.Record] = []
    with batch.executor_for(args.workers, args.scheduler, len(tasks)) as executor:
        progress = None if args.quiet else batch.BatchProgress(len(tasks), args.command)

        def on_done(record: batch.Record) -> None:
            done.append(record)
            if progress is not None:
                progress(record)

        try:
            result = batch.run_batch(tasks, executor, on_done=on_done)
            plot = batch.write_sweep_plot(result) if args.command == "sweep" else None
        except KeyboardInterrupt:
            if progress is not None:
                progress.close()
            kept = sum(not r.failed for r in done)
            print(
                f"{_PROG}: interrupted; {kept} of {len(tasks)} results written, no summary",
                file=sys.stderr,
            )
            return 130
        finally:
            if progress is not None:
                progress.close()
    for task, record in zip(result.tasks, result.records, strict=True):
        for text in record.warnings:
            print(f"{_PROG}: warning: {task.name}: {text}", file=sys.stderr)
    print(result.table())
    print(f"\nsummary written to {result.summary}")
    if plot is not None:
        print(f"plot written to {plot}")
    return 1 if result.failed else 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from ..painting.film.calibration import fit_spray, read_profile

    if args.program is not None or args.job is not None:
        return _cmd_calibrate_program(args)
    for name in ("speed", "standoff"):
        if getattr(args, name) is None:
            raise OutputError(f"calibrate needs --{name} (or --program and --job for readings "
                              "on a painted part)")  # fmt: skip
    inputs = [args.profile] + ([args.along] if args.along else [])
    out = check_output_path(args.out, inputs) if args.out is not None else None
    if args.report is not None:
        check_report_folder(args.report, inputs)
    profile = read_profile(args.profile)
    along = read_profile(args.along) if args.along else None
    cal = fit_spray(profile, args.speed, args.standoff, along)
    for note in cal.notes:
        print(f"{_PROG}: warning: {note}", file=sys.stderr)
    for warning in cal.warnings:
        print(f"{_PROG}: warning: {warning.message}", file=sys.stderr)
    if out is not None:
        text = cal.brush_yaml(os.path.basename(args.profile)).encode()
        write_output(out, lambda f: f.write(text))
    if args.report is not None:
        from ..analysis.calibration_report import write_calibration_report

        write_calibration_report(cal, args.report)
    if out is not None and str(out) == STDOUT:
        return 0
    print(cal.table())
    if out is not None:
        print(f"\nbrush block written to {out}")
    if args.report is not None:
        print(f"\nreport written to {args.report}")
    return 0


def _cmd_calibrate_program(args: argparse.Namespace) -> int:
    """``calibrate READINGS --program PLANNED.csv --job JOB``: the gun fitted on a painted part."""
    from ..painting.film.program_fit import fit_program, read_readings
    from ..painting.job import load_job

    if args.program is None or args.job is None:
        raise OutputError("readings on a painted part need both --program and --job")
    inputs = [args.profile, args.program, args.job]
    out = check_output_path(args.out, inputs) if args.out is not None else None
    job = load_job(args.job)
    table = read_csv(args.program)
    if table.trajectory.joint_names != job.robot.joint_names:
        raise OutputError(f"{args.program}: its joints are not those of {job.robot.name}")
    if "gun" not in table.extra:
        raise OutputError(f"{args.program} has no gun column: say when paint leaves the gun")
    tr = table.trajectory
    fit = fit_program(read_readings(args.profile), job, tr.q, table.extra["gun"] > 0.5, tr.dt)
    if out is not None:
        text = fit.brush_yaml(os.path.basename(args.profile)).encode()
        write_output(out, lambda f: f.write(text))
        if str(out) == STDOUT:
            return 0
    print(fit.table())
    if out is not None:
        print(f"\nbrush block written to {out}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from ..export.controllers.jobs import csv_program, plan_program

    source = args.job or args.scenario
    outputs = _outputs(args, [args.trajectory, source])
    out = outputs["out"]
    lang = _language(args, out)
    if lang is None:
        raise OutputError(
            f"{out} is no controller program: end it in "
            f"{', '.join(PROGRAM_SUFFIXES)} or give --format"
        )
    table = read_csv(args.trajectory)
    if args.job is not None:
        from ..painting.job import load_job

        job = load_job(args.job)
        program = csv_program(
            job, table.trajectory, table.extra, out, lang, source=args.trajectory,
            film=not args.no_film, allow_violations=args.allow_violations,
        )  # fmt: skip
    else:
        scenario = load_scenario(args.scenario)
        if table.trajectory.joint_names != scenario.robot.joint_names:
            raise OutputError(
                f"{args.trajectory}: its joints are not those of {scenario.robot.name}"
            )
        program = plan_program(
            scenario, table.trajectory, out, lang, args.allow_violations, from_csv=True
        )
    if "json" in outputs:
        doc = _json_bytes(program.to_dict())
        write_output(outputs["json"], lambda f: f.write(doc))
    for text in program.report.violations:
        print(f"{_PROG}: warning: written although {text}", file=sys.stderr)
    print(program.table())
    print(f"\n{program.report.format} program written to {out}")
    return 0


def _cmd_robots() -> int:
    width = max(len(n) for n in builtin_names())
    for name in builtin_names():
        print(f"{name:<{width}}  {BUILTINS[name].description}")
    return 0


def _cmd_robot_urdf(name: str) -> int:
    sys.stdout.write(urdf_text(name))
    return 0


def _run(args: argparse.Namespace, progress: _Progress | None) -> int:
    if args.command == "plan":
        return _cmd_plan(args, progress)
    if args.command == "compare":
        return _cmd_compare(args, progress)
    if args.command == "paint":
        return _cmd_paint(args, progress)
    if args.command == "film":
        return _cmd_film(args, progress)
    if args.command == "view":
        return _cmd_view(args, progress)
    if args.command in ("batch", "sweep"):
        return _cmd_batch(args)
    if args.command == "calibrate":
        return _cmd_calibrate(args)
    if args.command == "export":
        return _cmd_export(args)
    if args.command == "robots":
        return _cmd_robots()
    return _cmd_robot_urdf(args.name)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    Args:
        argv: the arguments without the program name; ``sys.argv[1:]`` if ``None``.
    """
    args = _parser().parse_args(argv)  # usage errors exit 2 here
    progress = None
    if getattr(args, "quiet", True) is False:
        progress = _Progress()
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning):
            warnings.simplefilter("ignore", category)
        warnings.showwarning = _show_warning
        try:
            code = _run(args, progress)
            sys.stdout.flush()  # a reader gone (``| head``) shows here, not at interpreter exit
            return code
        except LimitViolation as exc:
            if progress is not None:
                progress.close()
            print(
                f"{_PROG}: error: output breaks a limit, nothing written: {_one_line(exc)}",
                file=sys.stderr,
            )
            return 3
        except AcceptanceError as exc:
            if progress is not None:
                progress.close()
            print(f"{_PROG}: error: nothing written: {_one_line(exc)}", file=sys.stderr)
            return 3
        except SprayPlanError as exc:
            if progress is not None:
                progress.close()
            print(f"{_PROG}: error: {_one_line(exc)}", file=sys.stderr)
            return 2
        except BrokenPipeError:
            # the reader went away (``| head``): quiet exit, and no second error at shutdown
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, sys.stdout.fileno())
            except (OSError, ValueError):  # no real stdout (in-process, captured)
                pass
            return 141
        except KeyboardInterrupt:
            if progress is not None:
                progress.close()
            print(f"{_PROG}: interrupted; no output written", file=sys.stderr)
            return 130


if __name__ == "__main__":
    sys.exit(main())
