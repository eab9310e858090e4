"""Readers of the four program texts that share nothing with sprayplan's writers or readers.

Plain regular expressions over the lines; each returns a :class:`Read` with the point
times, the controller joint values, the gun switches as commanded, and the structural facts
the tests check. Forward kinematics is pinocchio's, on the robot's model.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


@dataclass
class Read:
    name: str
    times: np.ndarray
    q: np.ndarray  # controller units
    gun: list[tuple[float, bool]]
    facts: dict = field(default_factory=dict)


def read_urscript(text: str) -> Read:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    m = re.fullmatch(r"def (\w+)\(\):", lines[0])
    assert m, lines[0]
    name = m.group(1)
    assert lines[-2] == "end" and lines[-1] == f"{name}()"
    body = [ln for ln in lines[1:-2] if not ln.startswith("#")]
    mj = re.fullmatch(r"movej\(\[([^\]]*)\].*\)", body[0])
    assert mj, body[0]
    q = [[float(x) for x in mj.group(1).split(",")]]
    gun, periods = [], set()
    servo = re.compile(rf"servoj\(\[([^\]]*)\],\s*0,\s*0,\s*({NUM}),\s*({NUM}),\s*({NUM})\)")
    dout = re.compile(r"set_standard_digital_out\((\d+),\s*(True|False)\)")
    outputs = set()
    for ln in body[1:]:
        if s := servo.fullmatch(ln):
            q.append([float(x) for x in s.group(1).split(",")])
            periods.add(float(s.group(2)))
        elif d := dout.fullmatch(ln):
            gun.append((len(q) - 1, d.group(2) == "True"))
            outputs.add(int(d.group(1)))
        else:
            raise AssertionError(f"unexpected line {ln!r}")
    assert len(periods) == 1
    period = periods.pop()
    times = np.arange(len(q)) * period
    return Read(
        name,
        times,
        np.array(q),
        [(k * period, s) for k, s in gun],
        {"outputs": outputs, "period": period},
    )


def read_rapid(text: str) -> Read:
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("!")]
    m = re.fullmatch(r"MODULE (\w+)", lines[0])
    assert m and lines[-1] == "ENDMODULE"
    assert lines.count("PROC main()") == 1 and lines.count("ENDPROC") == 1
    targets = {}
    tgt = re.compile(r"CONST jointtarget (\w+) := \[\[([^\]]*)\],\[([^\]]*)\]\];")
    move = re.compile(
        rf"(MoveAbsJ|TriggAbsJ) (\w+), (\w+)(?:\\T:=({NUM}))?, "
        rf"(?:(\w+)(?:\\T2:=(\w+))?, )?(\w+), (\w+);"
    )
    trig = re.compile(rf"TriggIO (\w+), ({NUM})\\Time\\DOp:=(\w+), ([01]);")
    trigs, times, q, gun, signals, zones = {}, [], [], [], set(), []
    t = 0.0
    for ln in lines:
        if tm := tgt.fullmatch(ln):
            assert tm.group(1) not in targets, f"{tm.group(1)} defined twice"
            targets[tm.group(1)] = [float(x) for x in tm.group(2).split(",")]
        elif tr := trig.fullmatch(ln):
            trigs[tr.group(1)] = (float(tr.group(2)), tr.group(4) == "1")
            signals.add(tr.group(3))
        elif mv := move.fullmatch(ln):
            kind, target, _, sec, t1, t2, zone, _ = mv.groups()
            assert target in targets, f"{target} is not defined"
            if times:
                assert sec is not None
                t += float(sec)
            times.append(t)
            q.append(targets[target])
            zones.append(zone)
            if kind == "TriggAbsJ":
                for var in (t1, t2):
                    if var:
                        lead, state = trigs[var]
                        gun.append((t - lead, state))
            else:
                assert t1 is None
    return Read(
        m.group(1),
        np.array(times),
        np.array(q),
        gun,
        {"signals": signals, "zones": zones, "targets": len(targets)},
    )


def read_krl(text: str) -> Read:
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith(";")]
    m = re.fullmatch(r"DEF (\w+)\( \)", lines[0])
    assert m and lines[-1] == "END"
    assert lines.count("PTP_SPLINE") == 1 and lines.count("ENDSPLINE") == 1
    assert lines.index("PTP_SPLINE") < lines.index("ENDSPLINE")
    axes = re.compile(r"SPTP \{(.*)\}")
    q, parts, pending, trig_at, outputs = [], [], [], [], set()
    end = None
    inside = False
    for ln in lines[1:-1]:
        if ln == "PTP_SPLINE":
            inside = True
        elif ln == "ENDSPLINE":
            inside = False
        elif a := axes.fullmatch(ln):
            vals = dict(re.findall(rf"(A\d) ({NUM})", a.group(1)))
            q.append([float(vals[f"A{j}"]) for j in range(1, 7)])
            assert inside or len(q) == 1, "an SPTP outside the block after the first"
            trig_at += [(len(q) - 1, d, s) for d, s in pending]
            pending = []
        elif p := re.fullmatch(rf"TIME_BLOCK PART = ({NUM})", ln):
            parts.append(float(p.group(1)))
        elif e := re.fullmatch(rf"TIME_BLOCK END = ({NUM})", ln):
            end = float(e.group(1))
        elif g := re.fullmatch(
            rf"TRIGGER WHEN PATH = 0 DELAY = ({NUM}) DO \$OUT\[(\d+)\] = (TRUE|FALSE)", ln
        ):
            pending.append((float(g.group(1)), g.group(3) == "TRUE"))
            outputs.add(int(g.group(2)))
        elif ln != "TIME_BLOCK START":
            raise AssertionError(f"unexpected line {ln!r}")
    assert end is not None and len(parts) == len(q) - 1
    times = np.concatenate([[0.0], np.cumsum(parts) / sum(parts) * end])
    gun = [(times[k] + d / 1000.0, s) for k, d, s in trig_at]
    return Read(m.group(1), times, np.array(q), gun, {"outputs": outputs, "parts": sum(parts)})


def read_fanuc(text: str) -> Read:
    m = re.search(r"^/PROG\s+(\w+)", text, re.M)
    assert m
    sections = re.findall(r"^/(\w+)", text, re.M)
    assert sections == ["PROG", "ATTR", "MN", "POS", "END"], sections
    mn = text.split("/MN\n")[1].split("/POS\n")[0].splitlines()
    count = int(re.search(r"LINE_COUNT\s*=\s*(\d+);", text).group(1))
    pos = {}
    for num, body in re.findall(r"P\[(\d+)\]\{(.*?)\};", text.split("/POS\n")[1], re.S):
        vals = dict(re.findall(rf"(J\d)=\s*({NUM}) deg", body))
        assert "GP1:" in body and "UF : 0, UT : 1" in body
        pos[int(num)] = [float(vals[f"J{j}"]) for j in range(1, 7)]
    line = re.compile(
        rf"\s*(\d+):J P\[(\d+)\] (?:(100)%|({NUM})sec) (FINE|CNT100)"
        rf"(?: TB ({NUM})sec,DO\[(\d+)\]=(ON|OFF))?\s*;"
    )
    times, q, gun, outputs, used = [], [], [], set(), []
    for i, ln in enumerate(mn):
        g = line.fullmatch(ln)
        assert g, ln
        number, point, pct, sec, term, tb, out, state = g.groups()
        assert int(number) == i + 1
        used.append(int(point))
        times.append(0.0 if i == 0 else times[-1] + float(sec))
        q.append(pos[int(point)])
        if tb:
            gun.append((times[-1] - float(tb), state == "ON"))
            outputs.add(int(out))
    return Read(
        m.group(1),
        np.array(times),
        np.array(q),
        gun,
        {
            "line_count": count,
            "mn_lines": len(mn),
            "points": sorted(pos),
            "used": used,
            "outputs": outputs,
            "first": mn[0],
            "last": mn[-1],
        },
    )


READERS = {".script": read_urscript, ".mod": read_rapid, ".src": read_krl, ".ls": read_fanuc}


def tcp_positions(robot, q: np.ndarray) -> np.ndarray:
    """Pinocchio's forward kinematics of the TCP frame, (m, n) -> (m, 3)."""
    model = robot.model
    data = model.createData()
    fid = robot.tcp_frame_id
    out = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        out[k] = data.oMf[fid].translation
    return out
