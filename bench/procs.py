"""The one process runner: ``bench train --seeds``, ``bench grid``, ``bench evaluate --workers``
and ``bench tune``'s final seeds run their tasks through :func:`run_jobs`.

One spawn process per task, at most W alive, one torch thread each (``OMP_NUM_THREADS=1`` and
friends, set before the child imports numpy or torch).  A process per task (not a shared
``ProcessPoolExecutor``) is what makes a dead worker cost only its own task: when a worker is
killed (SIGKILL, out of memory) its task ends with ``worker died (signal N)`` and every other
task goes on, where a broken executor pool would fail them all.  A task's exception comes back
as its one line (:func:`bench.errors.failure_line`).  Every worker handles SIGINT/SIGTERM with
:func:`bench.signals.interrupt_once` and ends with its driver (:func:`bench.lock.die_with_parent`);
a driver stopped by Ctrl-C or SIGTERM stops the workers still alive
(:func:`bench.signals.stop_processes`) and starts no other.  ``in_process=True`` with one worker
runs the tasks one after the other in this process instead (the same ``on_done`` calls, the same
one-line failures; Ctrl-C propagates at once).

The scheduling loop (start up to W processes, wait on their pipes and sentinels) is ours; the
processes are :mod:`multiprocessing`'s.
"""

from __future__ import annotations

import importlib
import os
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable

from bench.errors import UserError, failure_line
from bench.lock import die_with_parent
from bench.signals import interrupt_once, starting_worker, stop_processes

__all__ = ["Job", "run_jobs", "death_reason", "THREAD_VARS"]


@dataclass
class Job:
    """``target`` (``"module:function"``) called with ``args`` in a fresh process."""

    key: Any
    target: str
    args: tuple = ()
    attempt: int = 1
    data: dict[str, Any] = field(default_factory=dict)


def _call(target: str, args: tuple) -> Any:
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)(*args)


def _child(target: str, args: tuple, conn, parent_pid: int | None = None) -> None:
    interrupt_once()
    die_with_parent(parent_pid)  # a SIGKILLed driver leaves no worker running on its own
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    try:
        message = ("ok", _call(target, args))
    except BaseException as exc:  # noqa: BLE001 - reported as this task's failure, on one line
        message = ("error", failure_line(exc))
    try:
        conn.send(message)
    except OSError:  # the parent is gone (it stopped us): nobody to tell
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


def run_jobs(jobs: list[Job], workers: int, on_done: OnDone,
             on_start: Callable[[Job], None] | None = None, on_tick: Callable[[list[Job]], None] | None = None,
             tick: float = 2.0, in_process: bool = False) -> None:
    """Run every job, ``workers`` processes at a time.

    ``on_done(job, ok, payload)`` gets the result (``ok``) or the error text,
    ``worker died (signal 9)`` included; it may return a job to run again (a
    retry); an exception it raises stops the run (the workers still alive are stopped).
    ``on_tick(running_jobs)`` is called about every ``tick`` seconds.  ``in_process``: with
    ``workers == 1``, no process at all (see the module docstring).
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait

    if workers < 1:
        raise UserError(f"--workers must be >= 1, got {workers}")
    if in_process and workers == 1:
        _run_here(jobs, on_done, on_start)
        return
    ctx = mp.get_context("spawn")
    pending = list(jobs)
    alive: dict[int, tuple[Job, Any, Any, list]] = {}  # sentinel -> (job, process, conn, [message])
    try:
        while pending or alive:
            while pending and len(alive) < workers:
                job = pending.pop(0)
                parent, child = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child, args=(job.target, job.args, child, os.getpid()), daemon=False)
                with _one_thread_env(), starting_worker():  # before the child imports numpy/torch
                    proc.start()
                child.close()
                alive[proc.sentinel] = (job, proc, parent, [])
                if on_start:
                    on_start(job)
            conns = {entry[2]: entry for entry in alive.values() if not entry[3]}
            ready = wait(list(alive) + list(conns), timeout=tick)
            for obj in ready:
                if obj in conns:
                    entry = conns[obj]
                    try:
                        entry[3].append(obj.recv())
                    except (EOFError, OSError):
                        entry[3].append(None)
            for sentinel in [s for s in ready if s in alive]:
                job, proc, conn, box = alive.pop(sentinel)
                proc.join()
                if not box and conn.poll():
                    try:
                        box.append(conn.recv())
                    except (EOFError, OSError):
                        pass
                conn.close()
                msg = box[0] if box else None
                if msg is None:
                    again = on_done(job, False, death_reason(proc.exitcode))
                else:
                    again = on_done(job, msg[0] == "ok", msg[1])
                if again is not None:
                    pending.append(again)
            if on_tick:
                on_tick([entry[0] for entry in alive.values()])
    finally:  # only on an exception (Ctrl-C, SIGTERM, on_done's): no worker is left running on its own
        stop_processes([entry[1] for entry in alive.values()])
