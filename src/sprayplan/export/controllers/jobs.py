"""Controller programs of a scenario's plan, a paint job's program, or a CSV planned before.

The three ways in, one way out (:func:`~.write.write_controller_program`):

* a scenario's plan (``sprayplan plan SCENARIO --out PROG.ext``): no gun, the TCP speed
  checked everywhere (:func:`plan_program`);
* a paint job's program (``sprayplan paint JOB --out PROG.ext``): the gun commands, the
  stroke ends kept as knots, and the job's clearance and spec re-checked on the rebuilt motion
  (:class:`~sprayplan.painting.rebuilt.RebuiltCheck`; :func:`paint_program`);
* a trajectory CSV planned earlier (``sprayplan export PLANNED.csv --job JOB.yaml``): the gun
  column's edges less the gun's delays are the commands (:func:`csv_program`).

A program for a controller is planned ``controller.margin`` under every limit
(:func:`for_controller`) and checked against the limits themselves, strictly: the room is
what the controller's rounding of the printed joints takes. A CSV planned at the very limits
(a job without a ``controller:`` section) is then refused with that figure.

May import: :mod:`sprayplan.painting`, :mod:`sprayplan.scenario` and what
:mod:`sprayplan.export.controllers` imports.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...controller import ControllerSettings
from ...errors import LimitViolation, OutputError
from ...painting.job import Job
from ...painting.paint import PaintResult
from ...painting.rebuilt import RebuiltCheck, RebuiltFigures, calibrated
from ...planning.limits import Limits
from ...planning.trajectory import Trajectory
from ...scenario import Scenario
from .program import ControllerInput, planning_limits
from .write import ControllerReport, write_controller_program

__all__ = [
    "JobProgram",
    "for_controller",
    "settings_of",
    "plan_program",
    "paint_program",
    "csv_program",
    "knots_to_keep",
]


@dataclass(frozen=True)
class JobProgram:
    """A written controller program and what its motion does in the cell and on the part.

    Attributes:
        report: the program's own figures (knots, lines, deviation, gun times, limits).
        figures: clearance and film of the rebuilt motion (``None`` for a scenario's plan).
    """

    report: ControllerReport
    figures: RebuiltFigures | None = None

    def table(self) -> str:
        """The report's table, and the clearance and spec share of the rebuilt motion."""
        lines = [self.report.table()]
        f = self.figures
        if f is not None:
            if f.min_clearance_mm is not None:
                lines.append(f"{'least clearance [mm]':<34}{f.min_clearance_mm:>12.1f}")
            if f.spec_share is not None:
                lines.append(f"{'share in the spec band [%]':<34}{100 * f.spec_share:>12.1f}")
            if f.film_mean_um is not None:
                lines.append(f"{'film mean [um]':<34}{f.film_mean_um:>12.2f}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, object]:
        """The ``--json`` figures: the report's, plus ``rebuilt_*`` clearance and film."""
        doc = dict(self.report.to_dict())
        if self.figures is not None:
            doc["rebuilt_min_clearance_mm"] = self.figures.min_clearance_mm
            doc["rebuilt_spec_share"] = self.figures.spec_share
            doc["rebuilt_film_mean_um"] = self.figures.film_mean_um
        return doc


def settings_of(source: Job | Scenario) -> ControllerSettings:
    """The file's ``controller:`` settings, or the defaults without that section."""
    return source.controller if source.controller is not None else ControllerSettings()


def for_controller(source: Job | Scenario) -> Job | Scenario:
    """``source`` as a controller program is planned: ``controller.margin`` under its limits."""
    settings = settings_of(source)
    limits = planning_limits(settings, source.limits)
    if isinstance(source, Scenario):
        return dataclasses.replace(source, limits=limits)
    speed = None if source.paint_speed is None else source.paint_speed * (1.0 - settings.margin)
    return dataclasses.replace(source, limits=limits, paint_speed=speed)


def _checked_limits(job: Job, planned: Job) -> Limits:
    """The limits a job's program is checked against: the job's own, at its painting speed.

    ``planned`` is the job as planned (its paint speed may come from the film loop, set
    ``margin`` under the speed the film needs).
    """
    margin = settings_of(job).margin
    return dataclasses.replace(job.limits, speed=planned.paint_limits.speed / (1.0 - margin))


def knots_to_keep(gun: np.ndarray, stroke: np.ndarray) -> tuple[int, ...]:
    """Sample indices that must be knots: every gun edge and stroke end, on both sides."""
    edges = np.flatnonzero(np.diff(np.asarray(gun, int)) != 0)
    edges = np.union1d(edges, np.flatnonzero(np.diff(np.asarray(stroke, int)) != 0))
    return tuple(int(k) for k in np.union1d(edges, edges + 1))


def _write(
    inp: ControllerInput,
    source: Job | Scenario,
    out: str | os.PathLike[str],
    language: str | None,
    check: RebuiltCheck | None,
    allow_violations: bool,
    from_csv: bool = False,
) -> JobProgram:
    """Write and verify the program; a CSV's violation says how to plan one that holds."""
    settings = settings_of(source)
    try:
        report = write_controller_program(
            inp,
            settings,
            out,
            language,
            extra_check=check,
            allow_violations=allow_violations,
            default_name=source.name,
        )
    except LimitViolation as exc:
        if not from_csv:  # planned here, under the margin: the message says enough
            raise
        hint = (
            f"a controller program is planned controller.margin ({100 * settings.margin:g} %) "
            "under the limits: plan it with --out PROG.ext, or give the file a controller: "
            "section before planning the CSV"
        )
        raise _Hinted(exc, hint) from None
    return JobProgram(report, None if check is None else check.figures)


class _Hinted(LimitViolation):
    """A :class:`LimitViolation` of a controller program, with what to do about it."""

    def __init__(self, exc: LimitViolation, hint: str) -> None:
        super().__init__(exc.limit_name, exc.joint, exc.time, exc.value, exc.limit)
        self.args = (f"{self.args[0]}; {hint}",)


def plan_program(
    scenario: Scenario,
    trajectory: Trajectory,
    out: str | os.PathLike[str],
    language: str | None = None,
    allow_violations: bool = False,
    *,
    from_csv: bool = False,
) -> JobProgram:
    """Write a scenario's planned ``trajectory`` (planned :func:`for_controller`).

    ``from_csv``: the trajectory was read back from a CSV (``sprayplan export``); a limit it
    breaks then comes with how to plan one that holds.
    """
    inp = ControllerInput.from_trajectory(trajectory, scenario.robot, scenario.limits)
    return _write(inp, scenario, out, language, None, allow_violations, from_csv)


def paint_program(
    job: Job,
    result: PaintResult,
    out: str | os.PathLike[str],
    language: str | None = None,
    *,
    film: bool = True,
    allow_violations: bool = False,
) -> JobProgram:
    """Write a paint job's program (``result`` of the job planned :func:`for_controller`).

    The job's clearance and, with ``film``, its spec are re-checked on the rebuilt motion.
    """
    program = result.program
    events = tuple((float(e.time), bool(e.state)) for e in program.trigger)
    gun = np.asarray(program.gun, bool)
    inp = ControllerInput.from_trajectory(
        program.trajectory,
        job.robot,
        _checked_limits(job, result.job),
        events,
        knots_to_keep(gun, program.stroke),
        gun,
    )
    check = RebuiltCheck(result.job, film=film)
    return _write(inp, job, out, language, check, allow_violations)


def csv_program(
    job: Job,
    trajectory: Trajectory,
    extra: dict[str, np.ndarray],
    out: str | os.PathLike[str],
    language: str | None = None,
    *,
    source: str | os.PathLike[str] = "",
    film: bool = True,
    allow_violations: bool = False,
) -> JobProgram:
    """Write a paint program read back from a CSV (``gun`` and ``stroke`` columns).

    The commands are the gun column's edges less ``gun.on_delay`` / ``gun.off_delay``; the
    TCP speed is checked against the job's ``limits.speed``; the film with the build rate
    calibrated on the CSV's own film, as ``paint`` calibrates it
    (:func:`~sprayplan.painting.rebuilt.calibrated`).

    Raises:
        OutputError: the CSV's joints are not the job's, or it has no gun column.
    """
    where = Path(os.fspath(source)).name or "the trajectory"
    if trajectory.joint_names != job.robot.joint_names:
        raise OutputError(
            f"{where}: its joints ({', '.join(trajectory.joint_names)}) are not those of the "
            f"job's robot {job.robot.name} ({', '.join(job.robot.joint_names)})"
        )
    if "gun" not in extra:
        raise OutputError(f"{where} has no gun column: say when paint leaves the gun")
    gun = np.asarray(extra["gun"]) > 0.5
    stroke = np.asarray(extra.get("stroke", np.zeros(len(gun))), int)
    t = trajectory.t
    events = []
    for k in np.flatnonzero(np.diff(gun.astype(int)) != 0):
        on = bool(gun[k + 1])
        delay = job.gun.on_delay if on else job.gun.off_delay
        events.append((float(t[k + 1]) - delay, on))
    inp = ControllerInput.from_trajectory(
        trajectory, job.robot, job.limits, tuple(events), knots_to_keep(gun, stroke), gun
    )
    planned = calibrated(job, trajectory.q, gun, trajectory.dt) if film else job
    check = RebuiltCheck(planned, film=film)
    return _write(inp, job, out, language, check, allow_violations, from_csv=True)
