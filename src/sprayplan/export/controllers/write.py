"""The public entry: :func:`write_controller_program` writes a program only once it is verified.

The steps: resolve the language (:func:`language_for`) and the settings for it; take the
planned motion on the controller's period grid; choose the knots (URScript: every period
sample) and refine them for the limits; print the program; read it back with the language's
grammar; rebuild the motion from that text and check it (:func:`~.verify.verify_program`);
and only then write the file, atomically. Any failure raises and writes nothing (unless
``allow_violations``, which writes and lists the failures in the report).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

import numpy as np

from ...controller import PROGRAM_FORMATS, PROGRAM_SUFFIXES, ControllerSettings, program_name
from ...errors import OutputError, ScenarioError
from ...planning.trajectory import Trajectory
from ..atomic import write_output
from . import fanuc, krl, rapid, urscript
from .knots import choose_knots, mandatory_knots, refine_knots
from .program import ControllerInput, GunCommand, ProgramData, Units, reference_samples
from .verify import painting_at, verify_program

__all__ = [
    "LANGUAGE_MODULES",
    "SUFFIXES",
    "FORMAT_NAMES",
    "ControllerReport",
    "language_for",
    "is_controller_path",
    "write_controller_program",
    "build_program",
]

#: The module of each language.
LANGUAGE_MODULES: dict[str, ModuleType] = {
    "ur": urscript,
    "abb": rapid,
    "kuka": krl,
    "fanuc": fanuc,
}
#: File extension -> language (each language module's ``SUFFIX``).
SUFFIXES: dict[str, str] = PROGRAM_SUFFIXES
#: Format name (``--format``) -> language.
FORMAT_NAMES: dict[str, str] = PROGRAM_FORMATS
#: The knots are chosen for ``tolerance * (1 - _TOLERANCE_ROOM)``: the rounding of the printed
#: joints (0.0001 deg: about 4 um at the TCP) then cannot push the deviation over the tolerance.
_TOLERANCE_ROOM = 0.02
_TITLE = {"ur": "URScript", "abb": "RAPID", "kuka": "KRL", "fanuc": "Fanuc TP"}


def is_controller_path(path: str | os.PathLike[str]) -> bool:
    """True when the file's extension is a controller program's (``.script .mod .src .ls``)."""
    return Path(os.fspath(path)).suffix.lower() in SUFFIXES


def language_for(
    path: str | os.PathLike[str] | None,
    override: str | None = None,
    settings: ControllerSettings | None = None,
) -> str:
    """The language to write: ``override``, else the file's extension, else ``settings.type``.

    ``override`` is a format or a type name (``urscript`` or ``ur``, ...).

    Raises:
        ScenarioError: ``override`` is no language (``controller.type``), or none is given
            and neither the extension nor the settings name one.
    """
    if override is not None:
        key = override.lower()
        lang = FORMAT_NAMES.get(key, key if key in LANGUAGE_MODULES else None)
        if lang is None:
            valid = ", ".join([*FORMAT_NAMES, *LANGUAGE_MODULES])
            raise ScenarioError(
                "controller.type",
                override,
                f"unknown controller format {override!r}; valid: {valid}",
            )
        return lang
    if path is not None and is_controller_path(path):
        return SUFFIXES[Path(os.fspath(path)).suffix.lower()]
    if settings is not None and settings.type is not None:
        return settings.type
    raise ScenarioError(
        "controller.type",
        None,
        "no controller language: give controller.type or an output ending in "
        + ", ".join(SUFFIXES),
    )


@dataclass(frozen=True)
class ControllerReport:
    """What was written, and how close the rebuilt motion is to the plan.

    Attributes:
        format: the language (``URScript``, ``RAPID``, ``KRL``, ``Fanuc TP``);
            language: its type (``ur``, ``abb``, ``kuka``, ``fanuc``).
        name: the program name; files: the files written (none when refused).
        knots: motion points written (URScript: servo samples, the start included).
        lines: lines of the program (Fanuc: of ``/MN``); max_lines: the language's limit.
        period: controller period [s]; tolerance: [m].
        deviation_linear_mm, deviation_spline_mm: largest TCP deviation of the joint-linear
            and the spline motion from the planned path [mm].
        gun_events: number of gun switches; gun_error_ms: their largest time error [ms].
        planned_time, written_time: cycle time of the plan and of the program [s].
        ratios: limit name -> worst ratio on the rebuilt motion; worst_joint: the joint.
        refinements: knot-refinement rounds (knots added for the limits).
        violations: failures written anyway (``allow_violations``).
    """

    format: str
    language: str
    name: str
    files: tuple[str, ...]
    knots: int
    lines: int
    max_lines: int | None
    period: float
    tolerance: float
    deviation_linear_mm: float
    deviation_spline_mm: float
    gun_events: int
    gun_error_ms: float
    planned_time: float
    written_time: float
    ratios: dict[str, float] = field(default_factory=dict)
    worst_joint: dict[str, str | None] = field(default_factory=dict)
    refinements: int = 0
    violations: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        """The figures as plain data (for ``--json``)."""
        return {
            "format": self.format,
            "language": self.language,
            "name": self.name,
            "files": list(self.files),
            "knots": self.knots,
            "lines": self.lines,
            "max_lines": self.max_lines,
            "period_s": self.period,
            "tolerance_m": self.tolerance,
            "max_deviation_linear_mm": self.deviation_linear_mm,
            "max_deviation_spline_mm": self.deviation_spline_mm,
            "gun_events": self.gun_events,
            "max_gun_error_ms": self.gun_error_ms,
            "cycle_time_planned_s": self.planned_time,
            "cycle_time_written_s": self.written_time,
            "limit_ratios": dict(self.ratios),
            "worst_joint": dict(self.worst_joint),
            "refinements": self.refinements,
            "violations": list(self.violations),
        }

    def table(self) -> str:
        """A few lines of text for the command line's summary."""
        worst = max(self.ratios, key=lambda k: self.ratios[k]) if self.ratios else "-"
        who = self.worst_joint.get(worst) or "TCP"
        files = ", ".join(self.files) if self.files else "(nothing written)"
        rows = [
            f"{self.format} program {self.name}: {files}",
            f"  knots {self.knots}, lines {self.lines}"
            + (f" (limit {self.max_lines})" if self.max_lines else "")
            + f", period {self.period * 1e3:g} ms",
            f"  TCP deviation: joint-linear {self.deviation_linear_mm:.3f} mm, spline "
            f"{self.deviation_spline_mm:.3f} mm (tolerance {self.tolerance * 1e3:.3f} mm)",
            f"  gun: {self.gun_events} switches, largest time error {self.gun_error_ms:.3f} ms",
            f"  cycle time: planned {self.planned_time:.3f} s, written {self.written_time:.3f} s",
            "  limit ratios on the rebuilt motion: "
            + ", ".join(f"{k} {v:.3f}" for k, v in self.ratios.items())
            + f" (worst {worst}, {who})",
        ]
        rows += [f"  VIOLATION: {v}" for v in self.violations]
        return "\n".join(rows)


def build_program(
    inp: ControllerInput, settings: ControllerSettings, language: str, name: str
) -> tuple[ProgramData, Units, int]:
    """The program to print (before any check): knots or servo samples, gun commands.

    Returns ``(program, units, refinement_rounds)``.
    """
    module = LANGUAGE_MODULES[language]
    n = inp.n_joints
    units = Units.of(settings.signs(n), settings.offsets_deg(n), module.DEGREES)
    period = float(settings.period)
    tg, qg = reference_samples(inp, period)
    qq = units.quantize(qg)
    G = len(tg)
    rounds = 0
    gun: list[GunCommand] = []
    if module.STREAMED:
        idx = np.arange(G)
        for te, state in inp.gun_events:
            gun.append(GunCommand(te, state, int(min(G - 1, round(te / period))), 0.0))
    else:
        tcp = inp.robot.fk_positions(inp.q)
        mand = mandatory_knots(inp, tg, period)
        # knots for a hair less than the tolerance: room for the printed joints' rounding
        aim = settings.tolerance * (1.0 - _TOLERANCE_ROOM)
        first = choose_knots(inp, tg, qq, aim, mand, tcp)
        choice = refine_knots(inp, tg, qq, first, period, aim, tcp, painting_at(inp, tg))
        idx, rounds = choice.index, choice.rounds
        where = {int(g): i for i, g in enumerate(idx)}
        for te, state in inp.gun_events:
            g = int(min(G - 1, math.ceil(te / period - 1e-9)))
            gun.append(GunCommand(te, state, where[g], max(0.0, float(tg[g] - te))))
    q_ctrl = units.rounded(units.to_controller(qg[idx]))
    prog = ProgramData(
        language,
        name,
        period,
        tg[idx],
        q_ctrl,
        tuple(gun),
        settings.gun_output,
        settings.lookahead_time,
        settings.gain,
    )
    return prog, units, rounds


def write_controller_program(
    inp: ControllerInput,
    settings: ControllerSettings,
    path: str | os.PathLike[str],
    language: str | None = None,
    *,
    extra_check: Callable[[Trajectory, tuple[tuple[float, bool], ...]], None] | None = None,
    allow_violations: bool = False,
    default_name: str | None = None,
    max_lines: int | None = None,
) -> ControllerReport:
    """Write the planned motion as a controller program, verified on its own text first.

    Args:
        inp: the planned motion (:class:`~.program.ControllerInput`).
        settings: the ``controller:`` settings.
        path: the program file (its extension picks the language unless ``language``).
        language: a format or type name (``urscript``/``ur``, ``rapid``/``abb``,
            ``krl``/``kuka``, ``fanuc``), overriding the extension.
        extra_check: called with the rebuilt motion (a
            :class:`~sprayplan.planning.trajectory.Trajectory` at the controller period) and
            the gun commands read back ((time [s], state) each); raises
            :class:`~sprayplan.errors.AcceptanceError` when the motion misses the job
            (clearance, film).
        allow_violations: write even when a check fails (the report lists the failures).
        default_name: the name to derive the program name from when ``settings.name`` is
            not given (the job or scenario file's stem); the output file's stem otherwise.
        max_lines: a lower line limit than the language's (tests); ``None``: the language's.

    Returns:
        The :class:`ControllerReport`.

    Raises:
        ScenarioError: a setting does not fit the language (naming ``controller.<field>``).
        OutputError: the robot does not have 6 joints, the program needs more lines than a
            file of the language holds, or the file cannot be written.
        LimitViolation: the rebuilt motion breaks a joint limit or the TCP speed.
        AcceptanceError: it leaves the tolerance, the gun times or the cycle time, or
            ``extra_check`` refused it.
    """
    lang = language_for(path, language, settings)
    module = LANGUAGE_MODULES[lang]
    s = settings.for_language(lang)
    n = inp.n_joints
    if n != 6:
        raise OutputError(
            f"a {_TITLE[lang]} program is written for 6 joints; the robot has {n} "
            "(extra axes are not written)"
        )
    s.check_joints(n)
    target = Path(os.fspath(path))
    name = program_name(s, lang, default_name or target.stem)
    if lang == "kuka" and target.stem.upper() != name:
        raise ScenarioError(
            "controller.name",
            name,
            f"a KRL file must carry its program's name: write {name}.src, not {target.name}",
        )
    prog, units, rounds = build_program(inp, s, lang, name)
    text = module.write(prog)
    parsed = module.read(text)
    limit = max_lines if max_lines is not None else module.MAX_LINES
    if limit is not None and parsed.lines > limit:
        raise OutputError(
            f"the {_TITLE[lang]} program needs {parsed.lines} lines, a file holds at most "
            f"{limit}; raise controller.tolerance or split the job"
        )
    ver = verify_program(
        parsed,
        inp,
        units,
        float(s.period),
        s.tolerance,
        streamed=module.STREAMED,
        output=s.gun_output,
        name=name,
        extra_check=extra_check,
    )
    if ver.failures and not allow_violations:
        raise ver.failures[0]
    written = write_output(target, lambda f: f.write(text.encode("utf-8")))
    return ControllerReport(
        format=_TITLE[lang],
        language=lang,
        name=name,
        files=(os.fspath(written),),
        knots=len(parsed.times),
        lines=parsed.lines,
        max_lines=limit,
        period=float(s.period),
        tolerance=s.tolerance,
        deviation_linear_mm=ver.deviation_linear * 1e3,
        deviation_spline_mm=ver.deviation_spline * 1e3,
        gun_events=len(parsed.gun),
        gun_error_ms=ver.gun_error * 1e3,
        planned_time=inp.duration,
        written_time=ver.written_time,
        ratios=dict(ver.check.ratios),
        worst_joint=dict(ver.check.joints),
        refinements=rounds,
        violations=tuple(str(f) for f in ver.failures),
    )
