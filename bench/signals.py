"""SIGTERM handled like Ctrl-C, so that ``kill PID``, ``timeout`` or a scheduler's cancel stops a
command cleanly: its worker processes are stopped with it (none is left training on its own),
interrupted runs are marked ``interrupted`` at their last checkpoint, and a grid's or a study's
bookkeeping is closed.  Python's default SIGTERM ends the process at once, skipping every
``finally``: before this module a killed ``bench grid`` left its workers training, orphaned.

Two handlers, because the two kinds of process need different things:

* the command (:func:`terminate_as_interrupt`, around :func:`bench.cli.main`'s work): SIGTERM raises
  :class:`KeyboardInterrupt` in the main thread; a second Ctrl-C still interrupts the clean-up, as
  users expect of a command line;
* a worker process (:func:`interrupt_once`, first thing in every spawned worker): the first SIGINT
  or SIGTERM raises :class:`KeyboardInterrupt` and later ones are ignored, so that the run's clean-up
  (writing its manifest) is not cut short when Ctrl-C reaches the worker from the terminal and its
  parent's SIGTERM follows.  A worker that does not end in time is SIGKILLed by its parent
  (:func:`stop_processes`).

A worker starts with SIGINT ignored (:func:`starting_worker` around its start: exec keeps an
ignored disposition) until :func:`interrupt_once` installs its handler, so a Ctrl-C while it is
still importing prints no traceback from it; its driver gets that Ctrl-C and stops it.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterable, Iterator

__all__ = ["terminate_as_interrupt", "interrupt_once", "starting_worker", "stop_processes", "STOP_GRACE_S"]

STOP_GRACE_S = 30.0
"""How long a parent waits for its stopped workers to write their manifests before SIGKILL."""


def _raise_interrupt(signum, frame):  # noqa: ARG001 - signal handler signature
    raise KeyboardInterrupt(f"signal {signum}")


@contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Within: SIGTERM raises KeyboardInterrupt in the main thread (elsewhere: nothing changes).
    The previous handler comes back on exit, so ``bench.cli.main()`` called from a Python program
    (a test, a notebook) leaves that program's SIGTERM as it was."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _ignore(signum, frame):  # noqa: ARG001 - signal handler signature
    """A later signal, ignored.  A Python handler, not SIG_IGN: a SIGTERM that arrived with the first
    SIGINT (Ctrl-C and the driver's SIGTERM together) would otherwise raise ``OSError: Signal 15
    ignored due to race condition`` in the middle of the clean-up."""


def _once(signum, frame):  # noqa: ARG001 - signal handler signature
    signal.signal(signal.SIGINT, _ignore)
    signal.signal(signal.SIGTERM, _ignore)
    raise KeyboardInterrupt(f"signal {signum}")


def interrupt_once() -> None:
    """In a worker process: the first SIGINT/SIGTERM raises KeyboardInterrupt, later ones are ignored.
    A SIGINT held back while the worker started (:func:`starting_worker`) is dropped: its driver had it."""
    if threading.current_thread() is threading.main_thread():
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # still ignored here: a pending one is dropped
        signal.signal(signal.SIGINT, _once)
        signal.signal(signal.SIGTERM, _once)


@contextmanager
def starting_worker() -> Iterator[None]:
    """Around the start of a worker process (in its driver's main thread): the worker inherits SIGINT
    ignored; meanwhile the driver holds SIGINT blocked, so a Ctrl-C in that moment reaches it just
    after (Linux never discards a blocked signal) instead of being lost. Only the calling thread
    blocks it: in a driver with other threads a Ctrl-C of that moment may land on one of them, where
    the disposition is SIG_IGN, and is dropped (the window is the few milliseconds of a process start)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def stop_processes(procs: Iterable, grace: float = STOP_GRACE_S) -> None:
    """Stop ``multiprocessing`` processes that are still alive: SIGTERM to all of them at once
    (a worker with :func:`interrupt_once` marks its run interrupted and exits), then wait up to
    ``grace`` seconds in all, then SIGKILL what is left."""
    import time

    alive = [p for p in procs if p.is_alive()]
    for p in alive:
        try:
            p.terminate()
        except (OSError, ValueError):  # ended meanwhile, or already closed
            pass
    deadline = time.monotonic() + grace
    for p in alive:
        p.join(timeout=max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join(timeout=5)
