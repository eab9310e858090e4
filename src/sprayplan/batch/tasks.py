"""Batch tasks and their records: one input file each, planned or painted by :func:`run_task`."""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import os
import re
import signal
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..controller import plans_under_margin
from ..errors import AcceptanceError, LimitViolation, OutputError, ScenarioError, SprayPlanError
from ..export import check_output_path, write_csv
from ..painting.job import is_job_file, load_job
from ..painting.paint import paint
from ..scenario import load_scenario, plan_scenario
from ..yamldoc import read_document

__all__ = [
    "OnDone",
    "Runner",
    "Kind",
    "Status",
    "Task",
    "Record",
    "SUMMARY_FILE",
    "SUMMARY_COLUMNS",
    "SWEEP_PLOT",
    "VARIANTS_DIR",
    "run_task",
    "batch_tasks",
    "expand_inputs",
]

SUMMARY_FILE = "summary.csv"
SWEEP_PLOT = "sweep.png"
VARIANTS_DIR = "variants"

#: Columns of ``summary.csv``, in order; a sweep puts its swept fields after ``name``. Every
#: figure is written exactly (the shortest text that reads back to the same float); a cell is
#: empty where the figure does not apply (film figures of a scenario, a failed task).
SUMMARY_COLUMNS = (
    "input",
    "name",
    "kind",
    "status",
    "output",
    "cycle_time_s",
    "worst_joint_velocity",
    "worst_joint_acceleration",
    "worst_joint_jerk",
    "worst_speed",
    "at_speed",
    "gun_on_at_speed",
    "strokes",
    "painted_length_m",
    "film_mean_um",
    "film_std_um",
    "film_cv",
    "film_min_um",
    "film_max_um",
    "film_within_10pct",
    "warnings",
    "error",
)
_FIGURES = SUMMARY_COLUMNS[5:-2]

#: Environment of worker processes: one BLAS/OpenMP/numba thread each, the pool is the
#: parallelism (read by the libraries when they load, so it is set before the workers start).
WORKER_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}

_RESERVED = {"summary"}  # output names taken by the batch itself (summary.csv)
_MAX_NAME = 180  # characters of an output stem; longer ones end in a hash


class Kind(str, enum.Enum):
    """What an input file is."""

    SCENARIO = "scenario"  # a path to plan (sprayplan plan)
    JOB = "job"  # a part to paint (sprayplan paint)


class Status(str, enum.Enum):
    """How a task ended."""

    OK = "ok"
    VIOLATION = "violation"  # written although it breaks a limit (allow_violations)
    FAILED = "failed"


@dataclass(frozen=True)
class Task:
    """One input of a batch, as a worker gets it (picklable, paths absolute).

    Attributes:
        index: position in the batch; the summary is sorted by it.
        name: output stem, unique in the batch: the worker writes ``<name>.csv``.
        source: the file to load [absolute path].
        out_dir: the output folder [absolute path].
        input: the input as the user named it (the summary's ``input`` column).
        params: swept field -> value, for a sweep's variant (empty in a batch).
        film: compute a paint job's film.
        allow_violations: write an output that breaks a limit (status ``violation``).
    """

    index: int
    name: str
    source: str
    out_dir: str
    input: str
    params: tuple[tuple[str, object], ...] = ()
    film: bool = True
    allow_violations: bool = False

    @property
    def output(self) -> str:
        """The file name the task writes in ``out_dir``."""
        return f"{self.name}.csv"


@dataclass(frozen=True)
class Record:
    """What a task gives back.

    Attributes:
        index: the task's index; name: its output stem.
        kind: scenario or job; ``None`` when the file could not be read.
        status: ok, violation (written anyway) or failed.
        figures: summary figures (column name -> number), empty when planning failed.
        error: the one-line message of the failure, or ``None``.
        outputs: the files written, names in the output folder.
        warnings: one-line warnings raised while planning.
    """

    index: int
    name: str
    kind: Kind | None
    status: Status
    figures: dict[str, float | int] = field(default_factory=dict)
    error: str | None = None
    outputs: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def failed(self) -> bool:
        """True when the task did not write its output."""
        return self.status is Status.FAILED


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _lost(task: Task, how: str) -> Record:
    return Record(task.index, task.name, None, Status.FAILED, error=how)


# ------------------------------------------------------------------------------ the worker


def _as_planned(source):
    """A job or scenario as the CLI plans it.

    ``controller.margin`` under its limits when the file has a ``controller:`` section, so that
    its CSV exports to a controller program.
    """
    if not plans_under_margin(source):
        return source
    from ..export.controllers.jobs import for_controller

    return for_controller(source)


def run_task(task: Task) -> Record:
    """Plan or paint one input and write ``<name>.csv``: the function every worker runs.

    Never raises for a problem of the task itself: a user error (its one-line message), a
    limit broken (nothing written unless ``allow_violations``) or an unexpected exception
    becomes the record's ``error``.
    """
    kind: Kind | None = None
    figures: dict[str, float | int] = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning):
            warnings.simplefilter("ignore", category)
        try:
            source = Path(task.source)
            read_document(source, "input")  # unreadable: no kind, the reader's message
            kind = Kind.JOB if is_job_file(source) else Kind.SCENARIO
            if kind is Kind.JOB:
                result = paint(_as_planned(load_job(source)), with_film=task.film)
                program = result.program
                figures = _job_figures(result.to_dict())
                violation, trajectory = program.violation(), program.trajectory
                violation = violation or result.unacceptable()  # clearance, spec, coverage
                extra = program.extra_columns()
            else:
                plan = plan_scenario(_as_planned(load_scenario(source)))
                figures = _scenario_figures(plan.summary())
                violation, trajectory, extra = plan.violation(), plan.trajectory, None
            status = Status.OK
            if violation is not None:
                if not task.allow_violations:
                    raise violation
                status = Status.VIOLATION
            write_csv(trajectory, Path(task.out_dir) / task.output, extra=extra)
            record = Record(task.index, task.name, kind, status, figures, None, (task.output,))
        except LimitViolation as exc:
            error = f"output breaks a limit, nothing written: {_one_line(exc)}"
            record = Record(task.index, task.name, kind, Status.FAILED, figures, error)
        except AcceptanceError as exc:
            error = f"{exc.criterion} missed, nothing written: {_one_line(exc)}"
            record = Record(task.index, task.name, kind, Status.FAILED, figures, error)
        except SprayPlanError as exc:
            record = Record(task.index, task.name, kind, Status.FAILED, figures, _one_line(exc))
        except Exception as exc:  # a bug: reported with the task, the batch goes on
            error = f"internal error ({type(exc).__name__}): {_one_line(exc)}"
            record = Record(task.index, task.name, kind, Status.FAILED, figures, error)
    notes = tuple(dict.fromkeys(_one_line(w.message) for w in caught))
    return dataclasses.replace(record, warnings=notes)


def _worst(worst: dict[str, float]) -> dict[str, float]:
    return {f"worst_{k}": float(v) for k, v in worst.items() if f"worst_{k}" in _FIGURES}


def _scenario_figures(summary: Any) -> dict[str, float | int]:
    return {
        "cycle_time_s": float(summary.duration),
        **_worst(summary.worst),
        "at_speed": float(summary.fraction_at_speed),
    }


def _job_figures(doc: dict[str, Any]) -> dict[str, float | int]:
    out: dict[str, float | int] = {"cycle_time_s": float(doc["cycle_time_s"])}
    out.update(_worst(doc["worst"]))
    out["gun_on_at_speed"] = float(doc["gun_on_at_speed"])
    out["strokes"] = int(doc["strokes"])
    out["painted_length_m"] = float(doc["painted_length_m"])
    for key in _FIGURES:
        if key.startswith("film_") and key in doc:
            out[key] = float(doc[key])
    return out


def _init_worker() -> None:
    """Worker processes leave Ctrl-C to the parent, which stops the whole pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# ------------------------------------------------------------------------- inputs, names
def _safe_name(text: str) -> str:
    """A file stem of letters, digits and ``._=+-`` only, not hidden, not an option."""
    name = re.sub(r"[^A-Za-z0-9._=+-]", "_", text) or "_"
    if name[0] in ".-":
        name = "_" + name[1:]
    if len(name) > _MAX_NAME:
        digest = hashlib.sha1(name.encode()).hexdigest()[:10]
        name = f"{name[: _MAX_NAME - 11]}-{digest}"
    return name


def _unique_names(stems: Iterable[str]) -> list[str]:
    """Safe names, made unique (also on case-insensitive file systems) by ``-2``, ``-3``, ...."""
    taken, out = set(_RESERVED), []
    for stem in stems:
        base = _safe_name(stem)
        name, k = base, 1
        while name.casefold() in taken:
            k += 1
            name = f"{base}-{k}"
        taken.add(name.casefold())
        out.append(name)
    return out


def expand_inputs(inputs: Sequence[str]) -> tuple[list[str], list[str]]:
    """The input files of a batch, in the order given; glob patterns expanded (sorted).

    A pattern (``*``, ``?``, ``[``) that names no existing file is expanded here, for shells
    that do not; a file given twice (the same file by its resolved path) is kept once.

    Returns:
        ``(inputs, notes)``: the files, and a one-line note per file left out.

    Raises:
        ScenarioError: no inputs, or a pattern matches no file.
    """
    files: list[str] = []
    for text in inputs:
        if any(c in text for c in "*?[") and not Path(text).exists():
            matches = sorted(str(p) for p in _glob(text))
            if not matches:
                raise ScenarioError("", text, f"no file matches {text}")
            files.extend(matches)
        else:
            files.append(text)
    if not files:
        raise ScenarioError("", None, "no input files given")
    seen: dict[str, str] = {}
    kept, notes = [], []
    for text in files:
        key = os.path.realpath(text)
        if key in seen:
            notes.append(f"{text} is {seen[key]} again; planned once")
            continue
        seen[key] = text
        kept.append(text)
    return kept, notes


def _glob(pattern: str) -> list[Path]:
    import glob

    return [Path(p) for p in glob.glob(os.path.expanduser(pattern), recursive=True)]


def _prepare_out_dir(out_dir: str | os.PathLike[str], inputs: Sequence[str]) -> Path:
    """Create the output folder if needed and check that the summary can be written there."""
    text = os.fspath(out_dir)
    if not text.strip():
        raise OutputError("output folder is empty; give a folder name")
    folder = Path(text)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"output folder {folder} is a file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output folder {folder}: {exc.strerror}") from None
    check_output_path(folder / SUMMARY_FILE, inputs)
    return folder.absolute()


def batch_tasks(
    inputs: Sequence[str],
    out_dir: str | os.PathLike[str],
    *,
    film: bool = True,
    allow_violations: bool = False,
) -> list[Task]:
    """One task per input file (see :func:`expand_inputs`), named after the file's stem.

    Creates ``out_dir`` if needed. A missing or invalid input is not an error here: its task
    fails, with the loader's message, and the others run.

    Raises:
        OutputError: ``out_dir`` is a file or cannot be written, or an output would be an input.
    """
    folder = _prepare_out_dir(out_dir, inputs)
    names = _unique_names(Path(p).stem for p in inputs)
    tasks = []
    for i, (text, name) in enumerate(zip(inputs, names, strict=True)):
        check_output_path(folder / f"{name}.csv", inputs)
        tasks.append(
            Task(
                index=i,
                name=name,
                source=os.path.abspath(text),
                out_dir=str(folder),
                input=text,
                film=film,
                allow_violations=allow_violations,
            )
        )
    return tasks


# ------------------------------------------------------------------------------- sweeps


#: Called with each record as its task finishes.
OnDone = Callable[[Record], None]
#: Runs one task (:func:`run_task` or a stand-in).
Runner = Callable[[Task], Record]
