"""The batch progress bar: tasks done, failed and running, on standard error."""

from __future__ import annotations

import sys
from typing import Any, TextIO

from .tasks import Record

__all__ = ["BatchProgress"]


class BatchProgress:
    """``on_done`` callback showing a batch's progress on stderr.

    On a terminal a ``rich`` progress bar (done/total, failures, elapsed, time left);
    otherwise one plain line per finished task, so logs stay readable.
    """

    def __init__(self, total: int, label: str = "batch", stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())
        self.total, self.label = total, label
        self.done = self.failed = 0
        self._bar: Any = None
        if self.tty:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=Console(file=self.stream, stderr=self.stream is sys.stderr),
                transient=True,
            )
            self._id = self._bar.add_task(f"sprayplan: {label}", total=total)
            self._bar.start()

    def __call__(self, record: Record) -> None:
        """Count one finished task and show it."""
        self.done += 1
        self.failed += record.failed
        if self._bar is not None:
            failed = f" ({self.failed} failed)" if self.failed else ""
            self._bar.update(
                self._id, completed=self.done, description=f"sprayplan: {self.label}{failed}"
            )
        else:
            what = record.status.value + (f": {record.error}" if record.error else "")
            self.stream.write(
                f"sprayplan: {self.label} {self.done}/{self.total} {record.name} {what}\n"
            )
            self.stream.flush()

    def close(self) -> None:
        """Remove the bar from the terminal."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


# ---------------------------------------------------------------------------- sweep plot
