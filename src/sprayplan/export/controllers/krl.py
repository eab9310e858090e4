"""KUKA KRL (``.src``): a first ``SPTP`` to the start, then one timed PTP spline block.

``DEF NAME( )`` ... ``END``; the file is ``NAME.src`` (KRL needs the file and its main
``DEF`` to share the name; 24 characters at most). The first ``SPTP {A1 .., ..., A6 ..}``
goes to the start and stops there (exact positioning, outside the block). The knots follow as
``SPTP`` segments of a ``PTP_SPLINE`` ... ``ENDSPLINE`` block (the spline block of joint
segments: a CP ``SPLINE`` block takes ``SPL``/``SLIN``/``SCIRC``), timed by one time block:
``TIME_BLOCK START`` before the first segment, ``TIME_BLOCK PART = %`` after each (its
share of the block's time, 6 decimals, written from the rounded running total so the shares
add up to 100: with fewer, a long block's knot times move by microseconds, which on segments of
a few periods shows in the joints' accelerations), ``TIME_BLOCK END = SECONDS``. Axis values
in deg, 4 decimals.

The gun: ``TRIGGER WHEN PATH = 0 DELAY = -MS DO $OUT[N] = TRUE|FALSE`` before the segment
whose end point is the first knot at or after the commanded time: ``PATH = 0`` refers to
that end point and the negative ``DELAY`` (whole ms) moves the switch that much earlier on
the motion's time base; the trigger is executed by the interpreter with the motion, so it
is safe against the advance run (unlike a ``$OUT`` assignment between motions, which the
advance run executes early or which stops it). The lead is below one period.

At most 2500 lines per file; a longer program is refused with the figure (raise the
tolerance or split the job): a spline block cannot hold a sub-program call, and a call
between blocks stops the robot, so a split would not run the verified motion.
"""

from __future__ import annotations

import numpy as np

from ...errors import OutputError
from ._text import Transformer, num, parse, parser
from .program import ParsedProgram, ProgramData

__all__ = ["LANGUAGE", "SUFFIX", "DEGREES", "MAX_LINES", "STREAMED", "write", "read"]

LANGUAGE = "kuka"
SUFFIX = ".src"
#: Digits after the point of a ``TIME_BLOCK PART`` [%].
_PART_DECIMALS = 6
DEGREES = True
MAX_LINES: int | None = 2500
STREAMED = False

GRAMMAR = r"""
start: "DEF" NAME "(" ")" sptp "PTP_SPLINE" "TIME_BLOCK" "START" item* end "ENDSPLINE" "END"
end: "TIME_BLOCK" "END" "=" NUMBER
?item: sptp | part | trigger
sptp: "SPTP" "{" axis ("," axis)* "}"
axis: AXIS NUMBER
part: "TIME_BLOCK" "PART" "=" NUMBER
trigger: "TRIGGER" "WHEN" "PATH" "=" NUMBER "DELAY" "=" NUMBER "DO" "$OUT" "[" INT "]" "=" BOOL
AXIS: /A[1-6]/
BOOL: "TRUE" | "FALSE"
NAME: /[A-Za-z_][A-Za-z0-9_]*/
NUMBER: /[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?/
INT: /\d+/
COMMENT: /;[^\n]*/
%ignore COMMENT
%ignore /\s+/
"""


def _axes(q: np.ndarray) -> str:
    return "{" + ", ".join(f"A{j + 1} {num(x, 4)}" for j, x in enumerate(q)) + "}"


def write(prog: ProgramData) -> str:
    """The ``.src`` of ``prog`` (``prog.q`` in deg)."""
    K = len(prog.q)
    T = float(prog.times[-1])
    by_point: dict[int, list] = {}
    for g in prog.gun:
        by_point.setdefault(g.point, []).append(g)
    lines = [
        f"DEF {prog.name}( )",
        f"  ; sprayplan: {K} knots [deg], one PTP spline block of {num(T, 3)} s",
        f"  SPTP {_axes(prog.q[0])}",
        "  PTP_SPLINE",
        "    TIME_BLOCK START",
    ]
    done = 0.0
    for k in range(1, K):
        for g in by_point.get(k, []):
            ms = int(round(g.lead * 1000))
            state = "TRUE" if g.state else "FALSE"
            lines.append(
                f"    TRIGGER WHEN PATH = 0 DELAY = {-ms} DO $OUT[{prog.output}] = {state}"
            )
        lines.append(f"    SPTP {_axes(prog.q[k])}")
        total = round(100.0 * float(prog.times[k]) / T, _PART_DECIMALS) if k < K - 1 else 100.0
        lines.append(f"    TIME_BLOCK PART = {num(total - done, _PART_DECIMALS)}")
        done = total
    lines += [f"    TIME_BLOCK END = {num(T, 3)}", "  ENDSPLINE", "END", ""]
    return "\n".join(lines)


class _Read(Transformer):
    def axis(self, items):
        return (str(items[0]), float(items[1]))

    def sptp(self, items):
        axes = dict(items)
        if sorted(axes) != [f"A{j}" for j in range(1, len(axes) + 1)]:
            raise OutputError(f"an SPTP gives the axes {', '.join(axes)}")
        return ("sptp", [axes[f"A{j}"] for j in range(1, len(axes) + 1)])

    def end(self, items):
        return float(items[0])

    def part(self, items):
        return ("part", float(items[0]))

    def trigger(self, items):
        return ("trigger", float(items[0]), float(items[1]), int(items[2]), str(items[3]) == "TRUE")


def read(text: str) -> ParsedProgram:
    """Knot times, axis values [deg] and gun switches of a ``.src`` written by :func:`write`."""
    tree = _Read().transform(parse(parser(GRAMMAR), text, "KRL"))
    name, first, *items, end_time = tree.children
    T = float(end_time)
    q = [first[1]]
    parts: list[float] = []
    pending: list[tuple[float, bool]] = []
    trig_of: list[tuple[int, float, bool]] = []
    outputs = set()
    expect_part = False
    for it in items:
        if it[0] == "trigger":
            if it[1] != 0:
                raise OutputError(f"a TRIGGER has PATH = {it[1]:g}; only 0 is written")
            pending.append((it[2], it[4]))
            outputs.add(it[3])
        elif it[0] == "sptp":
            if expect_part:
                raise OutputError("two SPTP segments without a TIME_BLOCK PART between them")
            q.append(it[1])
            trig_of += [(len(q) - 1, delay, state) for delay, state in pending]
            pending = []
            expect_part = True
        else:
            if not expect_part:
                raise OutputError("a TIME_BLOCK PART follows no segment")
            parts.append(it[1])
            expect_part = False
    if pending or expect_part:
        raise OutputError("the block ends with a TRIGGER or a segment without its PART")
    total = sum(parts)
    times = np.concatenate([[0.0], np.cumsum(parts) / total * T]) if parts else np.zeros(1)
    gun = tuple((float(times[k]) + delay / 1000.0, state) for k, delay, state in trig_of)
    return ParsedProgram(
        str(name),
        times,
        np.array(q),
        gun,
        len(text.splitlines()),
        outputs.pop() if len(outputs) == 1 else None,
        {"parts_sum": total},
    )
