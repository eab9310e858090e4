r"""ABB RAPID (``.mod``): a module of joint targets in deg and time-programmed ``MoveAbsJ``.

``MODULE NAME`` declares one ``CONST jointtarget pK`` per knot (deg, 4 decimals; external
axes 9E9) and ``PROC main()``: the first move is ``MoveAbsJ p1, v100, fine, tool0;`` to the
start at rest, every later one ``MoveAbsJ pK, v1000\T:=SECONDS, z0, tool0;``. With ``\T``
the move takes the written time (the speed data is then ignored), so the written times are
the planned ones; ``z0`` (0.3 mm) blends the knots inside the tolerance, the last is ``fine``.

The gun: ``TriggIO gunOn, LEAD\Time\DOp:=doN, 1;`` then ``TriggAbsJ pK, v1000\T:=SECONDS,
gunOn, z0, tool0;``. ``TriggAbsJ`` is the joint-target member of the ``TriggL``/``TriggJ``
family (axis-wise move to a jointtarget, with up to eight ``triggdata`` events; its
arguments are those of ``MoveAbsJ`` plus the trigger): ``TriggJ`` would take a robtarget, so
the controller's own inverse kinematics would choose the joints and the knots would no longer
be joint-exact. ``TriggIO`` with ``\Time`` switches the output ``LEAD`` seconds before the
robot reaches ``pK`` on the motion's own time base, not when the program pointer passes a
``SetDO`` (which runs ahead of the robot by the look-ahead). The knot is the first at or
after the commanded time, so ``0 <= LEAD < period`` (well inside ``TriggIO``'s range). An
on and an off at one knot are ``gunOn\T2:=gunOff``. The output is the signal ``doN``
(``N`` = ``controller.gun_output``), to be defined in the controller's I/O configuration.
At most 20000 lines per module; a longer program is refused with the figure (raise the
tolerance or split the job): a split into procedures of other modules would hold the motion
the same, but is not written.
"""

from __future__ import annotations

import numpy as np

from ...errors import OutputError
from ._text import Transformer, num, parse, parser
from .program import ParsedProgram, ProgramData

__all__ = ["LANGUAGE", "SUFFIX", "DEGREES", "MAX_LINES", "STREAMED", "write", "read"]

LANGUAGE = "abb"
SUFFIX = ".mod"
DEGREES = True
MAX_LINES: int | None = 20000
STREAMED = False

GRAMMAR = r"""
start: "MODULE" NAME decl* proc "ENDMODULE"
?decl: target | trigvar
target: "CONST" "jointtarget" NAME ":=" "[" vector "," vector "]" ";"
trigvar: "VAR" "triggdata" NAME ";"
proc: "PROC" NAME "(" ")" instr* "ENDPROC"
?instr: move | trigio | triggabsj
move: "MoveAbsJ" NAME "," speed "," NAME "," NAME ";"
triggabsj: "TriggAbsJ" NAME "," speed "," NAME t2? "," NAME "," NAME ";"
t2: "\\T2:=" NAME
speed: NAME time?
time: "\\T:=" NUMBER
trigio: "TriggIO" NAME "," NUMBER "\\Time" "\\DOp:=" NAME "," INT ";"
vector: "[" NUMBER ("," NUMBER)* "]"
NAME: /[A-Za-z][A-Za-z0-9_]*/
NUMBER: /[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?/
INT: /\d+/
COMMENT: /![^\n]*/
%ignore COMMENT
%ignore /\s+/
"""

_ZONE = "z0"


def write(prog: ProgramData) -> str:
    """The module of ``prog`` (``prog.q`` in deg)."""
    K = len(prog.q)
    by_point: dict[int, list] = {}
    for g in prog.gun:
        by_point.setdefault(g.point, []).append(g)
    lines = [
        f"MODULE {prog.name}",
        rf"  ! sprayplan: {K} joint targets [deg], moves timed with \T, gun on do{prog.output}",
    ]
    ext = "[9E9,9E9,9E9,9E9,9E9,9E9]"
    for k in range(K):
        vec = ",".join(num(x, 4) for x in prog.q[k])
        lines.append(f"  CONST jointtarget p{k + 1} := [[{vec}],{ext}];")
    lines += ["  VAR triggdata gunOn;", "  VAR triggdata gunOff;", "  PROC main()"]
    lines.append("    MoveAbsJ p1, v100, fine, tool0;")
    for k in range(1, K):
        dt = num(prog.times[k] - prog.times[k - 1], 3)
        zone = "fine" if k == K - 1 else _ZONE
        events = by_point.get(k, [])
        if len({g.state for g in events}) < len(events):
            raise OutputError(f"two gun switches of one state at knot {k + 1}")
        names = []
        for g in events:
            var = "gunOn" if g.state else "gunOff"
            names.append(var)
            lines.append(
                rf"    TriggIO {var}, {num(g.lead, 3)}\Time\DOp:=do{prog.output}, {int(g.state)};"
            )
        if names:
            trig = names[0] + (rf"\T2:={names[1]}" if len(names) > 1 else "")
            lines.append(rf"    TriggAbsJ p{k + 1}, v1000\T:={dt}, {trig}, {zone}, tool0;")
        else:
            lines.append(rf"    MoveAbsJ p{k + 1}, v1000\T:={dt}, {zone}, tool0;")
    lines += ["  ENDPROC", "ENDMODULE", ""]
    return "\n".join(lines)


class _Read(Transformer):
    def vector(self, items):
        return [float(x) for x in items]

    def target(self, items):
        return ("target", str(items[0]), items[1])

    def trigvar(self, items):
        return ("trigvar", str(items[0]))

    def time(self, items):
        return float(items[0])

    def speed(self, items):
        return items[1] if len(items) > 1 else None

    def t2(self, items):
        return ("t2", str(items[0]))

    def move(self, items):
        return ("move", str(items[0]), items[1], [], str(items[2]))

    def triggabsj(self, items):
        trig = [str(items[2])]
        rest = items[3:]
        if rest and isinstance(rest[0], tuple):
            trig.append(rest[0][1])
            rest = rest[1:]
        return ("move", str(items[0]), items[1], trig, str(rest[0]))

    def trigio(self, items):
        return ("trigio", str(items[0]), float(items[1]), str(items[2]), int(items[3]))

    def proc(self, items):
        return ("proc", str(items[0]), items[1:])


def read(text: str) -> ParsedProgram:
    """Knot times, joint targets [deg] and gun switches of a module written by :func:`write`."""
    tree = _Read().transform(parse(parser(GRAMMAR), text, "RAPID"))
    name, *decls, proc = tree.children
    targets = {d[1]: d[2] for d in decls if d[0] == "target"}
    trigvars = {d[1] for d in decls if d[0] == "trigvar"}
    triggers: dict[str, tuple[float, bool, str]] = {}
    times, q, gun, outputs = [], [], [], set()
    t = 0.0
    for ins in proc[2]:
        if ins[0] == "trigio":
            _, var, lead, signal, value = ins
            if var not in trigvars:
                raise OutputError(f"TriggIO sets {var}, which is not declared")
            triggers[var] = (lead, value == 1, signal)
            continue
        _, target, seconds, trig, zone = ins
        if target not in targets:
            raise OutputError(f"the move to {target} has no jointtarget {target}")
        if times and seconds is None:
            raise OutputError(rf"the move to {target} has no \T time")
        if not times and zone != "fine":
            raise OutputError("the first move is not a fine point")
        t = t + seconds if times else 0.0
        times.append(t)
        q.append(targets[target][:6])
        for var in trig:
            if var not in triggers:
                raise OutputError(f"TriggAbsJ to {target} uses {var} before a TriggIO sets it")
            lead, state, signal = triggers[var]
            gun.append((t - lead, state))
            outputs.add(signal)
    output = None
    if len(outputs) == 1:
        sig = outputs.pop()
        output = int(sig[2:]) if sig.lower().startswith("do") and sig[2:].isdigit() else None
    return ParsedProgram(
        str(name), np.array(times), np.array(q), tuple(gun), len(text.splitlines()), output
    )
