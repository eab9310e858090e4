"""Where a batch runs: in this process, on a local process pool, or on a Dask cluster."""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import multiprocessing
import os
import signal
import threading
import uuid
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

from ..errors import ScenarioError, SprayPlanError
from ..export import write_output
from .summary import BatchResult, summary_bytes
from .tasks import (
    SUMMARY_FILE,
    WORKER_ENV,
    OnDone,
    Record,
    Runner,
    Task,
    _init_worker,
    _lost,
    _one_line,
    run_task,
)

__all__ = [
    "Executor",
    "SerialExecutor",
    "PoolExecutor",
    "DaskExecutor",
    "executor_for",
    "default_workers",
    "run_batch",
]


class Executor(Protocol):
    """Runs tasks, calling ``on_done`` with each record as it finishes (any order)."""

    def run(self, runner: Runner, tasks: Sequence[Task], on_done: OnDone) -> None:
        """Run every task once (retries aside); returns when all have a record."""

    def close(self) -> None:
        """Release the workers."""


class SerialExecutor:
    """Every task in this process, in order."""

    def run(self, runner: Runner, tasks: Sequence[Task], on_done: OnDone) -> None:
        """Run the tasks one after the other."""
        for task in tasks:
            on_done(runner(task))

    def close(self) -> None:
        """Nothing to release."""

    def __enter__(self) -> SerialExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def default_workers() -> int:
    """The CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


@contextmanager
def _worker_environment() -> Iterator[None]:
    """:data:`WORKER_ENV` in ``os.environ`` while workers start (they inherit it)."""
    saved = {k: os.environ.get(k) for k in WORKER_ENV}
    os.environ.update(WORKER_ENV)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _context() -> Any:
    """The start method of worker processes: spawn (see the module docstring)."""
    return multiprocessing.get_context("spawn")


def _remove_temps(out_dir: str, names: Iterable[str]) -> None:
    """Remove the temporary files a killed worker left for the outputs ``names``.

    :func:`sprayplan.export.write_output` writes ``.<name>.<pid>.<token>.tmp`` beside the target.
    """
    folder = Path(out_dir)
    for name in names:
        for tmp in folder.glob(f".{name}.*.tmp"):
            tmp.unlink(missing_ok=True)


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ctrl-C ignored for a moment, in the main thread.

    A worker process started meanwhile inherits the ignored signal, so a Ctrl-C during its
    start-up (its imports, before :func:`_init_worker`) is left to the parent: no traceback.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _outcome(fut: cf.Future, task: Task) -> Record:
    """The record of a finished future; raises ``BrokenProcessPool`` if its worker died."""
    exc = fut.exception()
    if exc is None:
        return fut.result()
    if isinstance(exc, BrokenProcessPool):
        raise exc
    return _lost(task, f"worker error ({type(exc).__name__}): {_one_line(exc)}")  # runner bug


def _submit(pool: cf.ProcessPoolExecutor, runner: Runner, task: Task) -> cf.Future:
    with _sigint_ignored():  # the pool starts a worker process in submit when it needs one
        return pool.submit(runner, task)


class PoolExecutor:
    """A local pool of worker processes; reusable across batches until :meth:`close`.

    Args:
        workers: processes (default: :func:`default_workers`); never more than there are tasks.
        context: a ``multiprocessing`` context; default: spawn. (A forkserver is started
            with :data:`WORKER_ENV`; its preload list is the caller's.)
    """

    def __init__(self, workers: int | None = None, context: Any = None) -> None:
        self.workers = default_workers() if workers is None else int(workers)
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self._context = context
        self._pool: cf.ProcessPoolExecutor | None = None
        self._size = 0
        self.restarts = 0  # pools rebuilt after a worker was lost

    def _get_pool(self, size: int) -> cf.ProcessPoolExecutor:
        if self._pool is None or self._size < size:
            self._shutdown(kill=False)
            with _worker_environment():
                ctx = self._context or _context()
                if ctx.get_start_method() == "forkserver":
                    from multiprocessing import forkserver

                    forkserver.ensure_running()  # started with WORKER_ENV, once per process
            self._pool = cf.ProcessPoolExecutor(size, mp_context=ctx, initializer=_init_worker)
            self._size = size
        return self._pool

    def _shutdown(self, *, kill: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        processes = list((getattr(pool, "_processes", None) or {}).values())
        if kill:
            for p in processes:
                if p.is_alive():
                    p.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        for p in processes:
            p.join()

    def close(self) -> None:
        """Stop the workers (after the tasks they run)."""
        self._shutdown(kill=False)

    def __enter__(self) -> PoolExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self._shutdown(kill=exc[0] is not None)

    def run(self, runner: Runner, tasks: Sequence[Task], on_done: OnDone) -> None:
        """Run the tasks, at most ``workers`` at a time.

        A worker lost mid-task breaks the pool: finished tasks are kept, the pool is
        rebuilt, each task that was running is retried once on its own and reported if its
        worker dies again; the others are resubmitted. Ctrl-C kills the workers, removes
        what their unfinished writes left and raises ``KeyboardInterrupt``.
        """
        queue = list(tasks)
        suspects: list[Task] = []  # lost once: retried alone
        size = min(self.workers, len(queue))
        inflight: dict[cf.Future, Task] = {}
        try:
            with _worker_environment():
                while queue or suspects:
                    pool = self._get_pool(size)
                    try:
                        while suspects:
                            task = suspects[0]
                            fut = _submit(pool, runner, task)
                            inflight = {fut: task}
                            on_done(_outcome(fut, task))
                            suspects.pop(0)
                            inflight = {}
                        self._drain(pool, runner, queue, inflight, on_done)
                    except BrokenProcessPool:
                        self.restarts += 1
                        self._after_break(runner, queue, suspects, inflight, on_done)
                        inflight = {}
        except BaseException:
            self._shutdown(kill=True)
            for task in inflight.values():
                _remove_temps(task.out_dir, [task.output])
            raise

    def _drain(
        self,
        pool: cf.ProcessPoolExecutor,
        runner: Runner,
        queue: list[Task],
        inflight: dict[cf.Future, Task],
        on_done: OnDone,
    ) -> None:
        """Keep ``size`` tasks in flight until the queue is empty (tasks leave it when done)."""
        todo = iter(list(queue))
        for task in itertools.islice(todo, self._size):
            inflight[_submit(pool, runner, task)] = task
        while inflight:
            finished, _ = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                record = _outcome(fut, inflight[fut])  # BrokenProcessPool: a worker died
                task = inflight.pop(fut)
                queue.remove(task)
                on_done(record)
                nxt = next(todo, None)
                if nxt is not None:
                    inflight[_submit(pool, runner, nxt)] = nxt

    def _after_break(
        self,
        runner: Runner,
        queue: list[Task],
        suspects: list[Task],
        inflight: dict[cf.Future, Task],
        on_done: OnDone,
    ) -> None:
        self._shutdown(kill=True)
        for fut, task in inflight.items():
            exc = fut.exception() if fut.done() and not fut.cancelled() else None
            if fut.done() and not fut.cancelled() and not isinstance(exc, BrokenProcessPool):
                for pending in (queue, suspects):
                    if task in pending:
                        pending.remove(task)
                on_done(_outcome(fut, task))  # finished before the break: kept, not run again
                continue
            _remove_temps(task.out_dir, [task.output])
            if task in suspects:  # it was running alone: its worker died twice
                suspects.remove(task)
                on_done(
                    _lost(
                        task,
                        "worker process lost twice while planning it (killed, "
                        "or out of memory); not retried again",
                    )
                )
            elif task in queue:
                queue.remove(task)
                suspects.append(task)


class DaskExecutor:
    """The workers of a Dask ``distributed`` cluster (``pip install sprayplan[dask]``).

    Args:
        address: the scheduler, e.g. ``tcp://host:8786``; or give ``client``.
        client: an open ``distributed.Client`` (not closed by :meth:`close`).

    The workers need sprayplan installed and the input and output folders at the same paths
    (a shared file system), and are best run with one thread each (``dask worker
    --nthreads 1``): the planner holds the GIL, and a task's warnings are collected per
    process. Ctrl-C cancels the tasks not yet started; the cluster lets the running ones
    finish, and their outputs are written whole.
    """

    def __init__(self, address: str | None = None, client: Any = None) -> None:
        distributed = _distributed()
        self.address = address
        self._own = client is None
        if client is None:
            if not address:
                raise SprayPlanError("give the Dask scheduler's address, e.g. tcp://host:8786")
            try:
                client = distributed.Client(address, timeout="10s", set_as_default=False)
            except (OSError, TimeoutError, ValueError) as exc:
                raise SprayPlanError(
                    f"cannot reach the Dask scheduler at {address}: {_one_line(exc)}"
                ) from None
        self.client = client

    def run(self, runner: Runner, tasks: Sequence[Task], on_done: OnDone) -> None:
        """Submit every task (retried once on an exception), report each as it finishes."""
        distributed = _distributed()
        batch = uuid.uuid4().hex[:8]
        futures = {}
        for task in tasks:
            fut = self.client.submit(
                runner,
                task,
                key=f"sprayplan-{batch}-{task.index}-{task.name}",
                pure=False,
                retries=1,
            )
            futures[fut] = task
        try:
            for fut in distributed.as_completed(list(futures), loop=self.client.loop):
                task = futures[fut]
                try:
                    record = fut.result()
                except distributed.KilledWorker:
                    record = _lost(
                        task,
                        "Dask worker lost while planning it, every time the "
                        "scheduler retried it (KilledWorker)",
                    )
                except Exception as exc:
                    record = _lost(
                        task, f"Dask task failed ({type(exc).__name__}): {_one_line(exc)}"
                    )
                on_done(record)
        except BaseException:
            self.client.cancel(list(futures), force=True)
            raise

    def close(self) -> None:
        """Close the client this executor opened."""
        if self._own:
            self.client.close()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise SprayPlanError(
            "--scheduler needs Dask: install sprayplan[dask] (pip install 'sprayplan[dask]')"
        ) from None
    return distributed


def executor_for(
    workers: int | None = None, scheduler: str | None = None, tasks: int | None = None
) -> SerialExecutor | PoolExecutor | DaskExecutor:
    """The executor the command line asks for.

    Dask at ``scheduler``; else a local pool of ``workers`` (default: every CPU), or this
    process when that is 1 (or there is one task).
    """
    if scheduler is not None:
        return DaskExecutor(scheduler)
    n = default_workers() if workers is None else workers
    if tasks is not None:
        n = min(n, tasks)
    return SerialExecutor() if n <= 1 else PoolExecutor(n)


# ----------------------------------------------------------------------------- the batch
def run_batch(
    tasks: Sequence[Task],
    executor: SerialExecutor | PoolExecutor | DaskExecutor | Executor,
    *,
    on_done: OnDone | None = None,
    runner: Runner = run_task,
) -> BatchResult:
    """Run every task on ``executor`` and write ``summary.csv`` in the tasks' output folder.

    Args:
        tasks: from :func:`batch_tasks` or :func:`sweep_tasks` (one output folder).
        executor: serial, a local pool or Dask.
        on_done: called with each record as it finishes (progress).
        runner: the function a worker runs on a task (default :func:`run_task`); it must be
            picklable by reference (a module-level function).

    Returns:
        The records in the order of ``tasks``, whatever order they finished in.

    Raises:
        KeyboardInterrupt: after the workers were stopped; finished outputs stay, no summary.
    """
    if not tasks:
        raise ScenarioError("", None, "no input files given")
    records: dict[int, Record] = {}

    def done(record: Record) -> None:
        if record.index in records:  # a task reported twice: keep the first
            return
        records[record.index] = record
        if on_done is not None:
            on_done(record)

    executor.run(runner, tasks, done)
    ordered = tuple(records[t.index] for t in tasks)
    path = Path(tasks[0].out_dir) / SUMMARY_FILE
    data = summary_bytes(tasks, ordered)
    write_output(path, lambda f: f.write(data))
    return BatchResult(tuple(tasks), ordered, path)
