"""The batch summary: `summary.csv` in input order, a table to print, the sweep plot."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError
from ..export import write_output
from .sweeps import _value_text
from .tasks import _FIGURES, SUMMARY_COLUMNS, SWEEP_PLOT, Record, Task

__all__ = ["BatchResult", "summary_bytes", "summary_table", "write_sweep_plot"]


@dataclass(frozen=True)
class BatchResult:
    """The records of a batch, in input order, and where the summary went.

    Attributes:
        tasks: the tasks; records: one per task, same order.
        summary: the summary file written.
    """

    tasks: tuple[Task, ...]
    records: tuple[Record, ...]
    summary: Path

    @property
    def failed(self) -> tuple[Record, ...]:
        """The records of the tasks that wrote nothing."""
        return tuple(r for r in self.records if r.failed)

    def table(self) -> str:
        """The summary as text: one row per task, then one line per failure."""
        return summary_table(self.tasks, self.records)


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return _value_text(value)


def summary_bytes(tasks: Sequence[Task], records: Sequence[Record]) -> bytes:
    """``summary.csv``: :data:`SUMMARY_COLUMNS`, the swept fields after ``name``."""
    keys = [k for k, _ in tasks[0].params] if tasks else []
    header = [*SUMMARY_COLUMNS[:2], *keys, *SUMMARY_COLUMNS[2:]]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for task, rec in zip(tasks, records, strict=True):
        row = [task.input, task.name, *(_cell(v) for _, v in task.params)]
        row += [rec.kind.value if rec.kind else "", rec.status.value, ";".join(rec.outputs)]
        row += [_cell(rec.figures.get(k)) for k in _FIGURES]
        row += [" | ".join(rec.warnings), rec.error or ""]
        writer.writerow(row)
    return buffer.getvalue().encode("utf-8")


def _fmt(value: object, spec: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return format(value, spec)
    return str(value)


def summary_table(tasks: Sequence[Task], records: Sequence[Record]) -> str:
    """One row per task (name, swept values, status, figures), then one line per failure."""
    cols: list[tuple[str, str, str]] = [  # (figure, header, format)
        ("cycle_time_s", "cycle [s]", ".3f"),
        ("worst_joint_velocity", "vel", ".3f"),
        ("worst_joint_acceleration", "acc", ".3f"),
        ("worst_joint_jerk", "jerk", ".3f"),
        ("worst_speed", "speed", ".4f"),
        ("at_speed", "at speed", ".3f"),
        ("gun_on_at_speed", "gun on at speed", ".3f"),
        ("film_mean_um", "film [um]", ".2f"),
        ("film_cv", "film CV", ".4f"),
    ]
    cols = [c for c in cols if any(c[0] in r.figures for r in records)]
    keys = [k for k, _ in tasks[0].params] if tasks else []
    header = ["name", *keys, "status", *(h for _, h, _ in cols)]
    rows = []
    for task, rec in zip(tasks, records, strict=True):
        row = [task.name, *(_value_text(v) for _, v in task.params), rec.status.value]
        row += [_fmt(rec.figures.get(k), spec) for k, _, spec in cols]
        rows.append(row)
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    for row in rows:
        cells = [
            c.ljust(w) if i == 0 or i <= len(keys) + 1 else c.rjust(w)
            for i, (c, w) in enumerate(zip(row, widths, strict=True))
        ]
        lines.append("  ".join(cells).rstrip())
    lines.append("(vel, acc, jerk: worst ratio to the joint limits; speed: to the TCP speed)")
    ok = sum(not r.failed for r in records)
    lines.append(f"\n{ok} of {len(records)} written")
    for task, rec in zip(tasks, records, strict=True):
        if rec.failed:
            lines.append(f"failed: {task.name} ({task.input}): {rec.error}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ progress


def write_sweep_plot(result: BatchResult, path: str | os.PathLike[str] | None = None) -> Path:
    """Cycle time (and film CV when there is a part) over the swept values, as PNG.

    The first swept field is the x axis (numbers on a scale, text as categories); each
    combination of the other fields' values is one line. Failed variants are gaps.

    Returns:
        The file written (``sweep.png`` in the output folder by default).
    """
    from matplotlib.figure import Figure

    tasks, records = result.tasks, result.records
    keys = [k for k, _ in tasks[0].params]
    if not keys:
        raise ScenarioError("--set", None, "a sweep plot needs swept fields")
    film = any("film_cv" in r.figures for r in records)
    xs = [dict(t.params)[keys[0]] for t in tasks]
    numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs)
    categories = list(dict.fromkeys(_value_text(x) for x in xs))
    groups: dict[tuple, list[tuple[Task, Record]]] = {}
    for t, r in zip(tasks, records, strict=True):
        rest = tuple((k, _value_text(v)) for k, v in t.params[1:])
        groups.setdefault(rest, []).append((t, r))
    panels = [("cycle_time_s", "cycle time [s]")] + ([("film_cv", "film CV [-]")] if film else [])
    fig = Figure(figsize=(7.0, 2.6 * len(panels) + 0.4), dpi=110, layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (figure, ylabel) in zip(axes, panels, strict=True):
        for rest, members in groups.items():
            x = [
                float(dict(t.params)[keys[0]])
                if numeric
                else categories.index(_value_text(dict(t.params)[keys[0]]))
                for t, _ in members
            ]
            y = [
                float(r.figures.get(figure, math.nan)) if not r.failed else math.nan
                for _, r in members
            ]
            label = ", ".join(f"{k}={v}" for k, v in rest) or None
            ax.plot(x, y, marker="o", label=label)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if len(groups) > 1 and ax is axes[0]:
            ax.legend(fontsize=7)
    if not numeric:
        axes[-1].set_xticks(range(len(categories)), categories)
    axes[-1].set_xlabel(keys[0])
    axes[0].set_title(f"sweep of {Path(tasks[0].input).name}")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    target = Path(tasks[0].out_dir) / SWEEP_PLOT if path is None else Path(path)
    data = buffer.getvalue()
    return write_output(target, lambda f: f.write(data))
