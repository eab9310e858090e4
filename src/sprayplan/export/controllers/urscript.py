"""URScript (``.script``): one ``servoj`` per controller period, streamed.

The program is ``def NAME():`` ... ``end`` and then the call ``NAME()``. It moves to the
first sample at rest with ``movej``, then sends one
``servoj([q1, ..., q6], 0, 0, PERIOD, LOOKAHEAD, GAIN)`` per controller period (8 ms on a
CB3, 2 ms on an e-Series): each blocks for one period, so the line of sample ``j`` ends at
``j * PERIOD``. The gun is ``set_standard_digital_out(N, True|False)`` between the servoj
lines, after the servoj whose end is nearest to its commanded time (error <= PERIOD / 2).
Joint values in rad, 8 decimals (the differences of
samples 2 ms apart would turn a rounding to 1e-6 rad into up to 0.5 rad/s^2 of acceleration).
No line limit (a script is sent whole to the controller).
"""

from __future__ import annotations

import numpy as np

from ...errors import OutputError
from ._text import Transformer, num, parse, parser
from .program import ParsedProgram, ProgramData

__all__ = ["LANGUAGE", "SUFFIX", "DEGREES", "MAX_LINES", "STREAMED", "write", "read"]

LANGUAGE = "ur"
SUFFIX = ".script"
DEGREES = False
MAX_LINES: int | None = None
STREAMED = True

GRAMMAR = r"""
start: "def" NAME "(" ")" ":" stmt* "end" NAME "(" ")"
?stmt: movej | servoj | dout
movej: "movej" "(" vector ("," kwarg)* ")"
kwarg: NAME "=" NUMBER
servoj: "servoj" "(" vector "," NUMBER "," NUMBER "," NUMBER "," NUMBER "," NUMBER ")"
dout: "set_standard_digital_out" "(" INT "," BOOL ")"
vector: "[" NUMBER ("," NUMBER)* "]"
BOOL: "True" | "False"
NAME: /[A-Za-z_][A-Za-z0-9_]*/
NUMBER: /[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?/
INT: /\d+/
COMMENT: /#[^\n]*/
%ignore COMMENT
%ignore /\s+/
"""


def _vec(q: np.ndarray) -> str:
    return "[" + ", ".join(num(x, 8) for x in q) + "]"


def write(prog: ProgramData) -> str:
    """The script of ``prog`` (``prog.q``: the servo samples at ``prog.period``, rad)."""
    by_point: dict[int, list[bool]] = {}
    for g in prog.gun:
        by_point.setdefault(g.point, []).append(g.state)
    p = num(prog.period, 3)
    tail = f"0, 0, {p}, {num(prog.lookahead_time, 3)}, {num(prog.gain, 0)})"
    lines = [
        f"def {prog.name}():",
        f"  # sprayplan: {len(prog.q) - 1} servo samples every {p} s, joints in rad",
        f"  movej({_vec(prog.q[0])}, a=0.5, v=0.5)",
    ]
    out = prog.output

    def gun(k: int) -> None:
        for state in by_point.get(k, ()):
            lines.append(f"  set_standard_digital_out({out}, {state})")

    gun(0)
    for k in range(1, len(prog.q)):
        lines.append(f"  servoj({_vec(prog.q[k])}, {tail}")
        gun(k)
    lines += ["end", f"{prog.name}()", ""]
    return "\n".join(lines)


class _Read(Transformer):
    def vector(self, items):
        return [float(x) for x in items]

    def NUMBER(self, tok):
        return float(tok)

    def movej(self, items):
        return ("movej", items[0])

    def servoj(self, items):
        return ("servoj", items[0], float(items[3]))

    def dout(self, items):
        return ("dout", int(items[0]), str(items[1]) == "True")

    def kwarg(self, items):
        return ("kwarg",)


def read(text: str) -> ParsedProgram:
    """Servo samples, their times and the gun lines of a script written by :func:`write`."""
    tree = _Read().transform(parse(parser(GRAMMAR), text, "URScript"))
    name, *stmts, call = tree.children
    if str(call) != str(name):
        raise OutputError(f"the script defines {name} but calls {call}")
    if not stmts or stmts[0][0] != "movej":
        raise OutputError("the script does not start with a movej to the first sample")
    q = [stmts[0][1]]
    periods, gun, outputs = set(), [], set()
    for s in stmts[1:]:
        if s[0] == "servoj":
            q.append(s[1])
            periods.add(s[2])
        elif s[0] == "dout":
            gun.append((len(q) - 1, s[2]))
            outputs.add(s[1])
        else:
            raise OutputError("the script has a movej after the first line")
    if len(periods) > 1:
        raise OutputError(f"the servoj lines have several periods: {sorted(periods)}")
    period = periods.pop() if periods else 0.0
    times = np.arange(len(q)) * period
    return ParsedProgram(
        str(name),
        times,
        np.array(q),
        tuple((k * period, state) for k, state in gun),
        len(text.splitlines()),
        outputs.pop() if len(outputs) == 1 else None,
        {"period": period},
    )
