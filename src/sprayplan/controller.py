"""The ``controller:`` settings: which robot controller a program is written for, and how.

:class:`ControllerSettings` is a frozen dataclass validated in ``__post_init__``; every
error is a one-line :class:`~sprayplan.errors.ScenarioError` naming the field
(``controller.period``). :func:`read_controller` reads the section of a scenario or job file
through :class:`~sprayplan.yamldoc.Reader` (so the message also gives the line). What depends
on the language (the range of the gun's output number, the length of the program name) is
checked by :meth:`ControllerSettings.for_language`, once the language is known (from
``type``, or the output file's extension).

The languages (see :mod:`sprayplan.export.controllers` for what is written):

======== ============== ============== ================= ==================
type     language       period [s]     gun output        program name
======== ============== ============== ================= ==================
ur       URScript       0.008 (CB3)    0 .. 7            <= 63 chars
abb      ABB RAPID      0.004          1 .. 4096 (doN)   <= 32 chars
kuka     KUKA KRL       0.012          1 .. 4096 ($OUT)  <= 24 chars
fanuc    Fanuc TP       0.008          1 .. 512 (DO)     <= 8 chars
======== ============== ============== ================= ==================

May import: :mod:`sprayplan.errors`, :mod:`sprayplan.yamldoc`.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from .errors import ScenarioError
from .yamldoc import Reader, describe

__all__ = [
    "LANGUAGES",
    "PROGRAM_SUFFIXES",
    "PROGRAM_FORMATS",
    "DEFAULT_PERIOD",
    "OUTPUT_RANGE",
    "NAME_LENGTH",
    "ControllerSettings",
    "read_controller",
    "program_name",
    "plans_under_margin",
]

#: The controller types, in the order the messages list them.
LANGUAGES: tuple[str, ...] = ("ur", "abb", "kuka", "fanuc")
#: Program file extension -> controller type (``--out PROG.ext``).
PROGRAM_SUFFIXES: dict[str, str] = {".script": "ur", ".mod": "abb", ".src": "kuka", ".ls": "fanuc"}
#: Format name (``--format``) -> controller type.
PROGRAM_FORMATS: dict[str, str] = {
    "urscript": "ur",
    "rapid": "abb",
    "krl": "kuka",
    "fanuc": "fanuc",
}
#: The controller period each language defaults to [s].
DEFAULT_PERIOD: dict[str, float] = {"ur": 0.008, "abb": 0.004, "kuka": 0.012, "fanuc": 0.008}
#: Valid gun output numbers per language (inclusive).
OUTPUT_RANGE: dict[str, tuple[int, int]] = {
    "ur": (0, 7),  # set_standard_digital_out(0..7)
    "abb": (1, 4096),  # the signal do<N>, defined in the controller's I/O configuration
    "kuka": (1, 4096),  # $OUT[1..4096]
    "fanuc": (1, 512),  # DO[1..512]
}
#: Longest program name per language (Fanuc: 8 for every controller generation; R-30iB
#: takes 36, older ones 8).
NAME_LENGTH: dict[str, int] = {"ur": 63, "abb": 32, "kuka": 24, "fanuc": 8}

_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_FIELDS = (
    "type",
    "period",
    "gun_output",
    "tolerance",
    "name",
    "joint_sign",
    "joint_offset_deg",
    "lookahead_time",
    "gain",
    "margin",
)


def _fail(name: str, value: object, reason: str) -> ScenarioError:
    return ScenarioError(f"controller.{name}", value, reason)


def _real(name: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(name, value, f"must be a number [{unit}], got {describe(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise _fail(name, value, f"must be a finite number [{unit}], got {value}")
    return x


@dataclass(frozen=True)
class ControllerSettings:
    """How a program is written for a robot controller.

    Attributes:
        type: ``"ur"``, ``"abb"``, ``"kuka"`` or ``"fanuc"``; ``None``: the language of the
            output file's extension.
        period: the controller's interpolation (UR: servo) period [s], a positive multiple
            of 1 ms; ``None``: the language's default (:data:`DEFAULT_PERIOD`).
        gun_output: number of the digital output that switches the gun (range per
            language: :data:`OUTPUT_RANGE`).
        tolerance: largest TCP deviation of the joint-linear motion between knots from the
            planned path [m], > 0.
        name: the program name; ``None``: derived from the file name (sanitised to the
            language's identifier rules and length).
        joint_sign: (n,) +1 or -1 per joint: controller = sign * URDF + offset;
            ``None``: +1 each.
        joint_offset_deg: (n,) offset per joint [deg]; ``None``: 0 each.
        lookahead_time: URScript ``servoj`` lookahead time [s], 0.03 .. 0.2.
        gain: URScript ``servoj`` gain, 100 .. 2000.
        margin: share under every limit (TCP speed, joint velocity, acceleration, jerk) the
            program is planned for, in [0, 0.05): the controller's rounding of the written
            joints and its interpolation between knots then keep every limit, checked
            strictly (ratio <= 1) on the motion rebuilt from the written text
            (:func:`sprayplan.export.controllers.planning_limits`).
    """

    type: str | None = None
    period: float | None = None
    gun_output: int = 1
    tolerance: float = 0.0005
    name: str | None = None
    joint_sign: tuple[float, ...] | None = None
    joint_offset_deg: tuple[float, ...] | None = None
    lookahead_time: float = 0.1
    gain: float = 300.0
    margin: float = 0.002

    def __post_init__(self) -> None:
        if self.type is not None and self.type not in LANGUAGES:
            raise _fail(
                "type",
                self.type,
                f"unknown controller type {self.type!r}; valid: " + ", ".join(LANGUAGES),
            )
        if self.period is not None:
            p = _real("period", self.period, "s")
            ms = p * 1000.0
            if not p > 0 or abs(ms - round(ms)) > 1e-6 or round(ms) < 1:
                raise _fail(
                    "period", self.period, f"must be a positive multiple of 1 ms [s], got {p:g}"
                )
            object.__setattr__(self, "period", round(ms) / 1000.0)
        g = self.gun_output
        if isinstance(g, bool) or not isinstance(g, numbers.Integral):
            raise _fail("gun_output", g, f"must be a whole number, got {describe(g)}")
        if g < 0:
            raise _fail("gun_output", g, f"must be >= 0, got {g}")
        object.__setattr__(self, "gun_output", int(g))
        tol = _real("tolerance", self.tolerance, "m")
        if not tol > 0:
            raise _fail("tolerance", self.tolerance, f"must be > 0 [m], got {self.tolerance}")
        object.__setattr__(self, "tolerance", tol)
        if self.name is not None:
            if not isinstance(self.name, str) or not _IDENT.match(self.name):
                raise _fail(
                    "name",
                    self.name,
                    "must be a letter followed by letters, digits or _, got " + describe(self.name),
                )
        if self.joint_sign is not None:
            signs = tuple(_real(f"joint_sign[{i}]", s, "-") for i, s in enumerate(self.joint_sign))
            for i, s in enumerate(signs):
                if s not in (1.0, -1.0):
                    raise _fail(f"joint_sign[{i}]", s, f"must be 1 or -1, got {s:g}")
            object.__setattr__(self, "joint_sign", signs)
        if self.joint_offset_deg is not None:
            offs = tuple(
                _real(f"joint_offset_deg[{i}]", x, "deg")
                for i, x in enumerate(self.joint_offset_deg)
            )
            object.__setattr__(self, "joint_offset_deg", offs)
        la = _real("lookahead_time", self.lookahead_time, "s")
        if not 0.03 <= la <= 0.2:
            raise _fail("lookahead_time", la, f"must be in 0.03 .. 0.2 [s], got {la:g}")
        object.__setattr__(self, "lookahead_time", la)
        gain = _real("gain", self.gain, "-")
        if not 100 <= gain <= 2000:
            raise _fail("gain", gain, f"must be in 100 .. 2000, got {gain:g}")
        object.__setattr__(self, "gain", gain)
        margin = _real("margin", self.margin, "a fraction")
        if not 0.0 <= margin < 0.05:
            raise _fail("margin", self.margin, f"must be in [0, 0.05) (a fraction), got {margin:g}")
        object.__setattr__(self, "margin", margin)

    def for_language(self, language: str) -> ControllerSettings:
        """These settings resolved for ``language``: ``type`` and ``period`` set, checked.

        Raises:
            ScenarioError: ``type`` names another language, or the gun output or the name
                do not fit ``language`` (naming the field).
        """
        if language not in LANGUAGES:
            raise _fail(
                "type",
                language,
                f"unknown controller type {language!r}; valid: " + ", ".join(LANGUAGES),
            )
        if self.type is not None and self.type != language:
            raise _fail(
                "type",
                self.type,
                f"is {self.type!r} but the output is a {language!r} program; "
                "drop controller.type or write the matching extension",
            )
        lo, hi = OUTPUT_RANGE[language]
        if not lo <= self.gun_output <= hi:
            raise _fail(
                "gun_output",
                self.gun_output,
                f"out of range for {language}: valid {lo} .. {hi}, got {self.gun_output}",
            )
        if self.name is not None and len(self.name) > NAME_LENGTH[language]:
            raise _fail(
                "name",
                self.name,
                f"has {len(self.name)} characters; a {language} program name has at most "
                f"{NAME_LENGTH[language]}",
            )
        period = DEFAULT_PERIOD[language] if self.period is None else self.period
        return replace(self, type=language, period=period)

    def check_joints(self, n: int) -> None:
        """Refuse a ``joint_sign`` or ``joint_offset_deg`` that is not one value per joint."""
        for field in ("joint_sign", "joint_offset_deg"):
            value = getattr(self, field)
            if value is not None and len(value) != n:
                raise _fail(field, value, f"needs {n} values (one per joint), got {len(value)}")

    def signs(self, n: int) -> tuple[float, ...]:
        """(n,) sign per joint (+1 where not given)."""
        return self.joint_sign if self.joint_sign is not None else (1.0,) * n

    def offsets_deg(self, n: int) -> tuple[float, ...]:
        """(n,) offset per joint [deg] (0 where not given)."""
        return self.joint_offset_deg if self.joint_offset_deg is not None else (0.0,) * n


def plans_under_margin(source: Any, writes_program: bool = False) -> bool:
    """Whether ``source`` (a job or a scenario) is planned ``controller.margin`` under its limits.

    It is when a controller program is written from the plan, and whenever the file has a
    ``controller:`` section, so that every output of that file (a CSV included) exports to
    a program that holds the limits (:func:`sprayplan.export.controllers.jobs.for_controller`
    does the planning; this is the one place that says when).
    """
    return writes_program or getattr(source, "controller", None) is not None


def program_name(settings: ControllerSettings, language: str, fallback: str) -> str:
    """The program name: ``settings.name``, or ``fallback`` sanitised for ``language``.

    Sanitising keeps letters, digits and ``_`` (others become ``_``), puts a ``P`` before a
    leading digit or ``_``, cuts to :data:`NAME_LENGTH`, and upper-cases for Fanuc and KUKA.
    """
    if settings.name is not None:
        name = settings.name
    else:
        name = re.sub(r"[^A-Za-z0-9_]", "_", fallback) or "PROGRAM"
        if not name[0].isalpha():
            name = "P" + name
        name = name[: NAME_LENGTH[language]]
    return name.upper() if language in ("fanuc", "kuka") else name


def read_controller(
    rd: Reader, value: object, joint_names: Sequence[str], keys: Sequence[str | int] = ()
) -> ControllerSettings:
    """The ``controller:`` section of a scenario or job file.

    Args:
        rd: the file's reader (for the line numbers).
        value: the parsed section (a mapping; ``None`` for the defaults).
        joint_names: the robot's joint names (``joint_sign``, ``joint_offset_deg`` need one
            value each).
        keys: where the section is in the file (default: ``["controller"]`` at the top).

    Raises:
        ScenarioError: a field is unknown, of the wrong type or out of range, naming it
            (``controller.period``) and its line.
    """
    base = list(keys) or ["controller"]
    if value is None:
        return ControllerSettings()
    fields: dict[str, Any] = rd.mapping(value, base, (), _FIELDS)
    args: dict[str, Any] = {}
    n = len(joint_names)
    for name in _FIELDS:
        if name not in fields or fields[name] is None:
            continue
        v = fields[name]
        k = [*base, name]
        if name in ("type", "name"):
            v = rd.string(v, k, "a text")
            if name == "type":
                v = v.lower()
        elif name in ("period", "tolerance", "lookahead_time", "gain", "margin"):
            unit = {"period": "s", "tolerance": "m", "lookahead_time": "s", "gain": "-",
                    "margin": "a fraction"}[name]  # fmt: skip
            v = rd.number(v, k, unit, positive=False)
        elif name in ("joint_sign", "joint_offset_deg"):
            unit = "deg" if name == "joint_offset_deg" else "-"
            what = "one per joint: " + ", ".join(joint_names)
            v = tuple(float(x) for x in rd.numbers(v, k, n, unit, what))
        args[name] = v
    try:
        return ControllerSettings(**args)
    except ScenarioError as exc:
        field = exc.field.removeprefix("controller.")
        top = field.split("[")[0]
        index = [int(field.split("[")[1].rstrip("]"))] if "[" in field else []
        raise rd.fail([*base, top, *index], exc.value, exc.reason) from None
