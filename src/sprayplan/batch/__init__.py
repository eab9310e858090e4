"""Many plans at once: a batch of scenario files and paint jobs, and sweeps of one file.

Its rooms: :mod:`.tasks` (tasks, records, :func:`run_task`), :mod:`.sweeps` (``--set``
overrides and variants), :mod:`.executors` (serial, pool, Dask; :func:`run_batch`),
:mod:`.summary` (``summary.csv``, the table, the sweep plot) and :mod:`.progress` (the bar).
The CLI imports only the names below.

A batch is a list of :class:`Task` (one input file each, a unique output name, where to write)
run by an executor; each task runs in a worker as a pure function, :func:`run_task`, that
loads the file, plans it (a scenario, like ``sprayplan plan``) or paints it (a job with a
``part``, like ``sprayplan paint``), writes ``<name>.csv`` into the output folder itself,
atomically, and returns a small picklable :class:`Record`: the figures, or the error's
one-line message. The parent gathers the records and writes ``summary.csv`` (atomic) in the
order of the inputs, not of completion, so that the same inputs give the same bytes whatever
runs them:

* :class:`SerialExecutor`: in this process, one task after the other;
* :class:`PoolExecutor`: a local pool of processes (``concurrent.futures``) started by
  *spawn*: each worker imports sprayplan afresh with the parent's ``sys.path`` and one BLAS
  thread. Not *fork*, which copies the parent's threads' locks (a progress bar's, BLAS's)
  along with pinocchio's state; nor, by default, *forkserver*: on 2 workers it starts no
  faster than spawn (measured, ``bench/batch.py``), and Python 3.11 imports its preloaded
  modules before it takes the parent's ``sys.path``, so it can load another copy of
  sprayplan than the parent's (a checkout on ``sys.path`` over an installed one);
* :class:`DaskExecutor`: the workers of an existing Dask ``distributed`` cluster (the extra
  ``sprayplan[dask]``; the workers must see the input and output folders at the same paths).

Failures stay with their task: a user error, a plan that breaks a limit or an unexpected
exception makes that task's record an error, and the others run on. A worker process that
dies mid-task (killed, out of memory) breaks the local pool: the pool is rebuilt, tasks that
had finished are kept, the tasks that were running are retried once each *alone* (so that
the task that kills its worker is the one blamed, not a neighbour) and reported if the
worker dies again; tasks not yet started are resubmitted. On Dask the scheduler reschedules
a task whose worker died (the cluster's ``distributed.scheduler.allowed-failures``, default
3) and then reports ``KilledWorker``, which becomes the task's error. Outputs are written to
a temporary name and renamed, so a task that runs twice writes the same complete file once.

A sweep (:func:`sweep_tasks`) is a batch of variants of one file: ``--set`` overrides
(:func:`parse_set`: ``limits.speed=0.6:1.2:7``, ``brush.overlap=0.4,0.5,0.6``) applied to the
parsed YAML before validation, every combination, each variant written to
``variants/<name>.yaml`` in the output folder (relative robot and mesh paths made absolute,
so they still name the files beside the original) and planned from there; the summary gets
one column per swept field, and :func:`write_sweep_plot` draws cycle time (and film CV when
there is a part) over the swept values.
"""

from __future__ import annotations

from .executors import (
    DaskExecutor,
    Executor,
    PoolExecutor,
    SerialExecutor,
    default_workers,
    executor_for,
    run_batch,
)
from .progress import BatchProgress
from .summary import BatchResult, summary_bytes, summary_table, write_sweep_plot
from .sweeps import Override, parse_set, sweep_tasks
from .tasks import (
    SUMMARY_COLUMNS,
    SUMMARY_FILE,
    SWEEP_PLOT,
    VARIANTS_DIR,
    Kind,
    OnDone,
    Record,
    Runner,
    Status,
    Task,
    batch_tasks,
    expand_inputs,
    run_task,
)

__all__ = [
    "Kind",
    "Status",
    "Task",
    "Record",
    "BatchResult",
    "Override",
    "SUMMARY_FILE",
    "SUMMARY_COLUMNS",
    "SWEEP_PLOT",
    "VARIANTS_DIR",
    "run_task",
    "batch_tasks",
    "expand_inputs",
    "parse_set",
    "sweep_tasks",
    "Executor",
    "SerialExecutor",
    "PoolExecutor",
    "DaskExecutor",
    "executor_for",
    "default_workers",
    "run_batch",
    "summary_bytes",
    "write_sweep_plot",
    "BatchProgress",
    "OnDone",
    "Runner",
    "summary_table",
]
