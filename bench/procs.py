"""The one process runner: ``bench train --seeds``, ``bench grid``, ``bench evaluate --workers``
and ``bench tune``'s final seeds run their tasks through :func:`run_jobs`.

Spawn processes, at most W alive, one torch thread each (``OMP_NUM_THREADS=1`` and friends, set
before the child imports numpy or torch).  Each task gets a fresh process (training runs, grid
cells), or, with ``reuse=True``, a worker runs task after task (evaluations, seconds each, whose
cost would otherwise be the interpreter's start and imports).  Either way the processes are ours,
not a shared ``ProcessPoolExecutor``'s, which is what makes a dead worker cost only its own task:
when a worker is killed (SIGKILL, out of memory) the task it was running ends with ``worker died
(signal N)`` and every other task goes on (a new worker takes over), where a broken executor pool
would fail them all.  A task's exception comes back as its one line
(:func:`bench.errors.failure_line`).  Every worker starts with SIGINT ignored, then handles
SIGINT/SIGTERM with :func:`bench.signals.interrupt_once` and ends with its driver
(:func:`bench.lock.die_with_parent`); a driver stopped by Ctrl-C or SIGTERM stops the workers still
alive (:func:`bench.signals.stop_processes`) and starts no other.  ``in_process=True`` with one
worker runs the tasks one after the other in this process instead (the same ``on_done`` calls, the
same one-line failures; Ctrl-C propagates at once).

The scheduling loop (start up to W processes, hand them tasks, wait on their pipes and sentinels)
is ours; the processes are :mod:`multiprocessing`'s.
"""

from __future__ import annotations

import importlib
import os
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable

from bench.errors import UserError, failure_line
from bench.lock import die_with_parent
from bench.signals import STOP_GRACE_S, interrupt_once, starting_worker, stop_processes

__all__ = ["Job", "run_jobs", "death_reason", "THREAD_VARS"]


@dataclass
class Job:
    """``target`` (``"module:function"``) called with ``args`` in a worker process."""

    key: Any
    target: str
    args: tuple = ()
    attempt: int = 1
    data: dict[str, Any] = field(default_factory=dict)


def _call(target: str, args: tuple) -> Any:
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)(*args)


def _serve(conn, parent_pid: int | None, once: bool) -> None:
    """A worker: run each ``(target, args)`` the driver sends and send back ``("ok", result)`` or
    ``("error", one line)``, until it sends None (or, ``once``, after the first task)."""
    try:
        interrupt_once()  # from here a Ctrl-C ends this worker quietly (the except below)
        die_with_parent(parent_pid)  # a SIGKILLed driver leaves no worker running on its own
        os.environ["OMP_NUM_THREADS"] = "1"
        os.environ["MKL_NUM_THREADS"] = "1"
        while True:
            task = conn.recv()
            if task is None:
                return
            try:
                message = ("ok", _call(*task))
            except BaseException as exc:  # noqa: BLE001 - reported as this task's failure, on one line
                message = ("error", failure_line(exc))
                if not isinstance(exc, Exception):  # Ctrl-C, SIGTERM: this worker ends after saying so
                    once = True
            conn.send(message)
            if once:
                return
    except (EOFError, OSError, KeyboardInterrupt):  # the driver is gone, or stops us while we wait
        pass
    finally:
        conn.close()


THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


@contextmanager
def _one_thread_env():
    """The child inherits 1-thread BLAS/OpenMP settings (torch reads ``OMP_NUM_THREADS`` at import:
    one thread); the parent's environment is restored."""
    old = {k: os.environ.get(k) for k in THREAD_VARS}
    os.environ.update({k: "1" for k in THREAD_VARS})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def death_reason(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        return f"worker died (signal {-exitcode})"
    return f"worker exited with status {exitcode} without a result"


OnDone = Callable[[Job, bool, Any], "Job | None"]


def _run_here(jobs: list[Job], on_done: OnDone, on_start: Callable[[Job], None] | None) -> None:
    pending = list(jobs)
    while pending:
        job = pending.pop(0)
        if on_start:
            on_start(job)
        try:
            ok, payload = True, _call(job.target, job.args)
        except Exception as exc:  # noqa: BLE001 - this task's failure, on one line; Ctrl-C propagates
            ok, payload = False, failure_line(exc)
        again = on_done(job, ok, payload)
        if again is not None:
            pending.append(again)


@dataclass
class _Worker:
    proc: Any
    conn: Any
    job: Job | None = None  # the task it is running; None: idle (reuse) or ending (once)
    silent: bool = False    # its pipe closed without a result: its end (sentinel) says why


def run_jobs(jobs: list[Job], workers: int, on_done: OnDone,
             on_start: Callable[[Job], None] | None = None, on_tick: Callable[[list[Job]], None] | None = None,
             tick: float = 2.0, in_process: bool = False, reuse: bool = False) -> None:
    """Run every job, ``workers`` processes at a time.

    ``on_done(job, ok, payload)`` gets the result (``ok``) or the error text,
    ``worker died (signal 9)`` included; it may return a job to run again (a
    retry); an exception it raises stops the run (the workers still alive are stopped).
    ``on_tick(running_jobs)`` is called about every ``tick`` seconds.  ``reuse``: a worker runs
    task after task (for short tasks, whose cost would otherwise be the interpreter's start and
    imports; a killed worker still fails only the task it was running), else each task gets a
    fresh process.  ``in_process``: with ``workers == 1``, no process at all (module docstring).
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait

    if workers < 1:
        raise UserError(f"workers must be >= 1, got {workers}", settings=["workers"])
    if in_process and workers == 1:
        _run_here(jobs, on_done, on_start)
        return
    ctx = mp.get_context("spawn")
    pending = list(jobs)
    pool: list[_Worker] = []

    def give(w: _Worker, job: Job) -> None:
        try:
            w.conn.send((job.target, job.args))
        except OSError:  # an idle worker that died meanwhile: the job waits for another, its end is read below
            w.silent = True
            pending.insert(0, job)
            return
        w.job = job
        if on_start:
            on_start(job)

    def finished(w: _Worker, ok: bool, payload: Any) -> None:
        job, w.job = w.job, None
        again = on_done(job, ok, payload)
        if again is not None:
            pending.append(again)

    try:
        while pending or any(w.job is not None for w in pool):
            for w in pool:
                if reuse and w.job is None and not w.silent and pending:
                    give(w, pending.pop(0))
            while pending and len(pool) < workers:
                parent, child = ctx.Pipe(duplex=True)
                proc = ctx.Process(target=_serve, args=(child, os.getpid(), not reuse), daemon=False)
                with _one_thread_env(), starting_worker():  # before the child imports numpy/torch
                    proc.start()
                child.close()
                pool.append(_Worker(proc, parent))
                give(pool[-1], pending.pop(0))
            busy = [w for w in pool if w.job is not None and not w.silent]
            ready = wait([w.conn for w in busy] + [w.proc.sentinel for w in pool], timeout=tick)
            for w in [w for w in busy if w.conn in ready]:
                message = _receive(w)
                if message is not None:
                    finished(w, message[0] == "ok", message[1])
            for w in [w for w in pool if w.proc.sentinel in ready]:
                pool.remove(w)
                w.proc.join()
                message = _receive(w) if w.job is not None and not w.silent and w.conn.poll() else None
                if message is not None:  # its result came with its end
                    finished(w, message[0] == "ok", message[1])
                elif w.job is not None:
                    finished(w, False, death_reason(w.proc.exitcode))
                w.conn.close()
            if on_tick:
                on_tick([w.job for w in pool if w.job is not None])
        for w in pool:  # every task done: the idle workers end
            try:
                w.conn.send(None)
            except OSError:
                pass
        for w in pool:
            w.proc.join(timeout=STOP_GRACE_S)
    finally:  # on an exception (Ctrl-C, SIGTERM, on_done's), or a worker that would not end: none is left
        stop_processes([w.proc for w in pool])


def _receive(w: _Worker):
    """The worker's ``(status, payload)``, or None when its pipe closed without one (``silent``)."""
    try:
        return w.conn.recv()
    except (EOFError, OSError):
        w.silent = True
        return None
