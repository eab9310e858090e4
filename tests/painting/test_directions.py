"""The direction loop's pieces (painting/directions.py) and the loop itself in paint().

``to_try`` orders the rasters (an explicit direction first, then the others to name one that
works), ``try_raster`` turns a planner's failure into an outcome, ``choose`` picks the
fastest feasible candidate that reaches the coverage; ``paint`` runs the loop and stops after
an explicit direction that plans. The planner here is a stand-in that records its calls, so
the choice is checked against outcomes set by the test.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sprayplan.errors import IKError, ScenarioError
from sprayplan.painting import directions
from sprayplan.painting.directions import Candidate, Coverage, choose, to_try, try_raster
from sprayplan.painting.part.kinds import Panel
from sprayplan.painting.settings import Brush, Direction, Raster
from tools import gen_parts

BRUSH = Brush(fan_width=0.25, standoff=0.2, overlap=0.5)


def _panel() -> Panel:
    return Panel(center=[2.0, 0.2, 1.35], normal=[-1, 0, 0], up=[0, 0, 1], width=1.2, height=0.6)


def _program(cycle: float, violation=None):
    return SimpleNamespace(
        violation=lambda: violation,
        summary=lambda: SimpleNamespace(cycle_time=cycle, gun_on_at_speed=1.0),
    )


def _candidate(name: str, cycle: float | None, share: float = 1.0) -> Candidate:
    cov = Coverage(share=share, area=1.0, bare_area=0.0, bare_center=None, bare_largest=0.0)
    program = None if cycle is None else _program(cycle)
    return Candidate(name, Raster(), None, program, cov if program else None, f"{name} {cycle}")


def test_to_try_puts_an_explicit_direction_first_and_names_every_other_once():
    from sprayplan.painting.part.kinds import MeshPart

    part = MeshPart(gen_parts.PARTS["saddle"]())
    auto = to_try(part, Raster(Direction.AUTO))
    names = [directions._name(r.direction) for r in auto]
    assert names[:2] == ["horizontal", "vertical"] and len(set(names)) == len(names)
    explicit = to_try(part, Raster("vertical"))
    got = [directions._name(r.direction) for r in explicit]
    assert got[0] == "vertical" and sorted(got) == sorted(names)
    # a panel's only candidate is horizontal (its edges are its principal axes)
    assert [r.direction for r in to_try(_panel(), Raster(Direction.AUTO))] == [Direction.HORIZONTAL]


def test_choose_takes_the_fastest_that_reaches_the_coverage():
    tried = [_candidate("a", 20.0, share=0.97), _candidate("b", 22.0), _candidate("c", None)]
    assert choose(tried, True, 0.98).chosen.name == "b"  # a is faster but leaves bare area
    assert choose(tried, True, 0.95).chosen.name == "a"
    tp = choose(tried, True, 0.95)
    assert [c.name for c in tp.tried] == ["a", "b", "c"] and tp.auto


def test_an_explicit_direction_that_fails_names_the_one_that_works():
    first = Candidate("vertical", Raster("vertical"), None, None, None, "refused: reach",
                      IKError(3, 0.1, 0, (1e-3, 0.0), "reach"))  # fmt: skip
    with pytest.raises(ScenarioError) as info:
        choose([first, _candidate("horizontal", 21.0)], False, 0.98)
    assert info.value.field == "raster.direction"
    assert "raster.direction horizontal plans" in str(info.value)
    with pytest.raises(IKError):  # and none works: its own error
        choose([first, _candidate("horizontal", None)], False, 0.98)


def test_try_raster_keeps_a_failure_as_the_candidates_outcome():
    def refuse(job, path):
        raise IKError(5, 0.1, 0, (1e-3, 0.0), "reach")

    got = try_raster(_panel(), BRUSH, Raster("horizontal"), refuse, None)
    assert got.program is None and got.outcome.startswith("refused:")
    assert isinstance(got.error, IKError)


def test_paint_runs_the_loop_and_stops_after_an_explicit_direction_that_plans(monkeypatch):
    """The loop is in paint(): one candidate tried for an explicit direction that plans,
    every candidate for auto (a mesh)."""
    from sprayplan.painting import paint as paint_module
    from sprayplan.painting.part.kinds import MeshPart

    calls = []

    def fake_try(part, brush, raster, planner, job):
        calls.append(directions._name(raster.direction))
        return _candidate(calls[-1], 10.0 + len(calls))

    monkeypatch.setattr(directions, "try_raster", fake_try)
    job = SimpleNamespace(
        part=MeshPart(gen_parts.PARTS["saddle"]()), surfaces=None, brush=BRUSH, coverage=0.98,
        raster=Raster("vertical"),
    )  # fmt: skip
    result = paint_module.paint(job, with_film=False)
    assert calls == ["vertical"] and result.tool_path.chosen.name == "vertical"
    calls.clear()
    job.raster = Raster(Direction.AUTO)
    result = paint_module.paint(job, with_film=False)
    assert calls[:2] == ["horizontal", "vertical"] and len(calls) >= 2
    assert result.tool_path.chosen.name == "horizontal"  # the fastest
    assert np.isfinite(result.program.summary().cycle_time)
