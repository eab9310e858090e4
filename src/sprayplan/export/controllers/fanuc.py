"""Fanuc TP in ASCII (``.ls``): joint moves with a time per segment, positions in joint form.

``/PROG NAME`` (8 characters: every controller generation takes that), ``/ATTR`` (its
``LINE_COUNT`` is the number of ``/MN`` lines), ``/MN``: the first line
``J P[1] 100% FINE ;`` goes to the start and stops, every later one
``J P[i] SECONDSsec CNT100 ;`` takes the written time (a multiple of the interpolation
period, 3 decimals) and blends; the last is ``FINE``. ``/POS`` holds each ``P[i]`` in joint
representation, ``P[i]{ GP1: UF : 0, UT : 1, J1= .. deg, ..., J6= .. deg };`` (4 decimals),
and ``/END`` closes the file.

The gun is the motion option ``TB SECONDSsec,DO[N]=ON|OFF`` (time before) of the line whose
point is the first knot at or after the commanded time: the output switches that long
before the robot reaches the point, on the motion's time base (a ``DO[N]=ON`` line of its
own would run when the program pointer passes it, ahead of the robot). One ``TB`` per line:
two switches at one knot are refused.

At most 9999 lines in ``/MN``; a longer program is refused with the figure (raise the
tolerance or split the job): a ``CALL`` between ``CNT`` moves is not guaranteed to keep the
blend, so a split would not run the verified motion.
"""

from __future__ import annotations

import re

import numpy as np

from ...errors import OutputError
from ._text import Transformer, num, parse, parser
from .program import ParsedProgram, ProgramData

__all__ = ["LANGUAGE", "SUFFIX", "DEGREES", "MAX_LINES", "STREAMED", "write", "read"]

LANGUAGE = "fanuc"
SUFFIX = ".ls"
DEGREES = True
MAX_LINES: int | None = 9999
STREAMED = False

GRAMMAR = r"""
start: "/PROG" NAME attr "/MN" mline* "/POS" pos* "/END"
attr: "/ATTR" ATTR_LINE*
ATTR_LINE: /[A-Z][^\n]*/
mline: INT ":" "J" "P" "[" INT "]" speed term tb? ";"
speed: NUMBER "%" -> percent
     | NUMBER "sec" -> seconds
term: "FINE" -> fine
    | "CNT" INT -> cnt
tb: "TB" NUMBER "sec" "," "DO" "[" INT "]" "=" ONOFF
ONOFF: "ON" | "OFF"
pos: "P" "[" INT "]" "{" "GP1" ":" "UF" ":" INT "," "UT" ":" INT "," joint ("," joint)* "}" ";"
joint: JOINT "=" NUMBER "deg"
JOINT: /J[1-9]/
NAME: /[A-Za-z][A-Za-z0-9_]*/
NUMBER: /[-+]?(\d+\.?\d*|\.\d+)/
INT: /\d+/
%ignore /\s+/
"""


_ATTR = """/ATTR
OWNER\t\t= MNEDITOR;
COMMENT\t\t= "sprayplan";
PROG_SIZE\t= 0;
CREATE\t\t= DATE 00-01-01  TIME 00:00:00;
MODIFIED\t= DATE 00-01-01  TIME 00:00:00;
FILE_NAME\t= ;
VERSION\t\t= 0;
LINE_COUNT\t= {lines};
MEMORY_SIZE\t= 0;
PROTECT\t\t= READ_WRITE;
TCD:  STACK_SIZE\t= 0,
      TASK_PRIORITY\t= 50,
      TIME_SLICE\t= 0,
      BUSY_LAMP_OFF\t= 0,
      ABORT_REQUEST\t= 0,
      PAUSE_REQUEST\t= 0;
DEFAULT_GROUP\t= 1,*,*,*,*;
CONTROL_CODE\t= 00000000 00000000;"""


def write(prog: ProgramData) -> str:
    """The ``.ls`` of ``prog`` (``prog.q`` in deg)."""
    K = len(prog.q)
    by_point: dict[int, list] = {}
    for g in prog.gun:
        by_point.setdefault(g.point, []).append(g)
    mn = [f"{1:4d}:J P[1] 100% FINE    ;"]
    for k in range(1, K):
        events = by_point.get(k, [])
        if len(events) > 1:
            raise OutputError(
                f"two gun switches before point P[{k + 1}]; a Fanuc line takes one TB"
            )
        term = "FINE" if k == K - 1 else "CNT100"
        tb = ""
        if events:
            g = events[0]
            tb = f" TB {num(g.lead, 3)}sec,DO[{prog.output}]={'ON' if g.state else 'OFF'}"
        sec = num(prog.times[k] - prog.times[k - 1], 3)
        mn.append(f"{k + 1:4d}:J P[{k + 1}] {sec}sec {term}{tb}    ;")
    pos = []
    for k in range(K):
        joints = [f"J{j + 1}= {num(x, 4):>10} deg" for j, x in enumerate(prog.q[k])]
        pos += [
            f"P[{k + 1}]{{",
            "   GP1:",
            "\tUF : 0, UT : 1,",
            "\t" + ",\t".join(joints[:3]) + ",",
            "\t" + ",\t".join(joints[3:]),
            "};",
        ]
    text = [f"/PROG  {prog.name}", _ATTR.format(lines=len(mn)), "/MN", *mn, "/POS", *pos, "/END"]
    return "\n".join(text) + "\n"


class _Read(Transformer):
    def attr(self, items):
        return ("attr", [str(x) for x in items])

    def percent(self, items):
        return None

    def seconds(self, items):
        return float(items[0])

    def fine(self, items):
        return "FINE"

    def cnt(self, items):
        return f"CNT{int(items[0])}"

    def tb(self, items):
        return (float(items[0]), int(items[1]), str(items[2]) == "ON")

    def mline(self, items):
        tb = items[4] if len(items) > 4 else None
        return ("mline", int(items[0]), int(items[1]), items[2], items[3], tb)

    def joint(self, items):
        return (str(items[0]), float(items[1]))

    def pos(self, items):
        joints = dict(items[3:])
        return ("pos", int(items[0]), [joints[f"J{j}"] for j in range(1, len(joints) + 1)])


def read(text: str) -> ParsedProgram:
    """Point times, joint values [deg] and gun switches of an ``.ls`` written by :func:`write`."""
    tree = _Read().transform(parse(parser(GRAMMAR), text, "Fanuc TP"))
    name, attr, *rest = tree.children
    mlines = [r for r in rest if r[0] == "mline"]
    positions = {r[1]: r[2] for r in rest if r[0] == "pos"}
    count = None
    for line in attr[1]:
        m = re.match(r"LINE_COUNT\s*=\s*(\d+)\s*;", line)
        if m:
            count = int(m.group(1))
    if count != len(mlines):
        raise OutputError(f"LINE_COUNT is {count} but /MN has {len(mlines)} lines")
    times, q, gun, outputs = [], [], [], set()
    for i, (_, number, point, sec, term, tb) in enumerate(mlines):
        if number != i + 1:
            raise OutputError(f"/MN line {i + 1} is numbered {number}")
        if point not in positions:
            raise OutputError(f"/MN line {number} moves to P[{point}], which /POS lacks")
        if i == 0:
            if sec is not None or term != "FINE":
                raise OutputError("the first move is not J P[..] 100% FINE")
            times.append(0.0)
        else:
            if sec is None:
                raise OutputError(f"/MN line {number} has no time in sec")
            times.append(times[-1] + sec)
        q.append(positions[point])
        if tb is not None:
            gun.append((times[-1] - tb[0], tb[2]))
            outputs.add(tb[1])
    return ParsedProgram(
        str(name),
        np.array(times),
        np.array(q),
        tuple(gun),
        len(mlines),
        outputs.pop() if len(outputs) == 1 else None,
    )
