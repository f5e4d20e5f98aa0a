"""One writer per folder, and no worker outliving its driver.

:func:`exclusive` holds an exclusive lock on a folder (a run folder, a grid folder, a table or
report folder) for the whole of a write.  The lock itself is :mod:`filelock`'s ``FileLock``: an
advisory ``flock`` on a lock file, which the kernel releases when its holder dies, however it dies
(a SIGKILLed holder leaves no lock behind).  It is tried once (``timeout=0``): a second writer
stops at once with one ``error:`` line naming the holder, never waits.  Beside the lock file a
small JSON file (:data:`HOLDER`) records the holder's PID, host, start time and command, only for
that message; it is removed on release, so finding one on acquiring means its writer died
without releasing, and the take-over is said in one ``warning:`` line.

The lock files of a run folder lie beside it (``<env>/<algo>/.seed0.lock``, so the run folder's
own file set is unchanged); a grid, table or report folder holds its own (``<folder>/.bench.lock``).
Every name ends in ``.lock``, which the repository's ``.gitignore`` ignores.

:func:`die_with_parent` is the other half: a worker process asks the kernel for SIGTERM when its
parent dies (Linux ``PR_SET_PDEATHSIG`` through ``prctl``), and, everywhere, a watchdog thread
polls ``os.getppid()`` for the same.  A SIGKILLed ``bench grid`` or ``bench train --seeds`` then
leaves no worker training on its own (before, orphans went on writing their run folders with
PPID 1 while a rerun trained the same folder).  The poll and the prctl call are ours (a few lines:
no maintained library offers parent-death handling for multiprocessing workers).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from bench.errors import UserError

__all__ = ["FOLDER_LOCK", "exclusive", "lock_path_for_run", "die_with_parent", "discard", "holder_of"]

FOLDER_LOCK = ".bench.lock"
HOLDER = ".holder.lock"  # suffix of the JSON beside a lock file: <stem>.holder.lock
POLL_S = 1.0             # the watchdog's getppid() period
GRACE_S = 60.0           # after SIGTERM, a worker that has not ended is SIGKILLed by its watchdog


def lock_path_for_run(run_dir: Path) -> Path:
    """A run folder's lock file: beside the folder (``.seed0.lock``), not in it
    (:attr:`bench.runfolder.RunFolder.lock`)."""
    from bench.runfolder import RunFolder

    return RunFolder(run_dir).lock


def _holder_path(lock: Path) -> Path:
    return lock.with_name(lock.name[: -len(".lock")] + HOLDER)


def holder_of(lock: Path) -> dict | None:
    """The holder record beside ``lock`` (None when absent or unreadable)."""
    try:
        data = json.loads(_holder_path(Path(lock)).read_text())
        return data if isinstance(data, dict) else None
    except (OSError, ValueError):
        return None


def _describe(holder: dict | None) -> str:
    if not holder:
        return "another process (it has not recorded itself yet)"
    cmd = f": {holder['command']}" if holder.get("command") else ""
    return f"PID {holder.get('pid')} on {holder.get('host')}, since {holder.get('since')}{cmd}"


def pid_alive(pid) -> bool:
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError, ValueError, TypeError):
        return True  # exists but not ours, or unknown: not provably dead
    return True


@contextmanager
def exclusive(lock: Path | str, what: str, setting: str = "out") -> Iterator[None]:
    """Hold the lock file ``lock`` for the block; ``what`` names the folder in the messages, ``setting``
    the setting that chose it (a command shows its flag).

    Raises :class:`UserError` at once when another live process holds it.  Creates the lock's
    folder if needed (the caller removes what it created when it fails later).
    """
    from filelock import FileLock, Timeout

    lock = Path(lock)
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot write to output folder '{lock.parent}' ({exc.strerror or exc}); "
                        f"choose a writable {setting}", settings=[setting]) from None
    flock = FileLock(str(lock), timeout=0, thread_local=False)
    try:
        flock.acquire()
    except Timeout:
        raise UserError(f"'{what}' is being written by another bench command ({_describe(holder_of(lock))}); "
                        f"wait for it to finish or stop it, then run this again") from None
    except OSError as exc:
        raise UserError(f"cannot write to output folder '{lock.parent}' (locking it: {exc.strerror or exc}); "
                        f"choose a writable {setting}", settings=[setting]) from None
    try:
        stale = holder_of(lock)
        here = socket.gethostname()
        if stale and not (stale.get("pid") == os.getpid() and stale.get("host") == here):
            gone = ("that process is gone" if stale.get("host") == here and not pid_alive(stale.get("pid"))
                    else "it no longer holds the lock")
            print(f"warning: took over the lock of '{what}' left by {_describe(stale)} ({gone}; it ended without "
                  f"releasing it); what it was writing is checked as usual", file=sys.stderr, flush=True)
        _record_holder(lock)
        yield
    finally:
        try:
            _holder_path(lock).unlink(missing_ok=True)
        except OSError:
            pass
        flock.release()


def _record_holder(lock: Path) -> None:
    from bench.io import atomic_write_json
    from bench.provenance import command_line, now_iso

    try:
        atomic_write_json(_holder_path(lock), {"pid": os.getpid(), "host": socket.gethostname(),
                                               "since": now_iso(), "command": command_line()})
    except OSError:  # a full disk: the lock holds all the same, only the message loses its detail
        pass


def discard(lock: Path | str) -> None:
    """Remove a held lock's files (its folder is being removed: a build that failed)."""
    lock = Path(lock)
    for path in (lock, _holder_path(lock)):
        path.unlink(missing_ok=True)


# ------------------------------------------------------------------- parent death
PR_SET_PDEATHSIG = 1


def _prctl_pdeathsig(sig: int) -> bool:
    """Linux: ask for ``sig`` when the parent dies; False where prctl is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def die_with_parent(parent_pid: int | None = None) -> None:
    """In a worker process: end (SIGTERM, then SIGKILL after :data:`GRACE_S`) when the parent dies.

    ``parent_pid``: the parent as the parent saw itself (so a parent that died before this call
    is noticed too).  SIGTERM, not SIGKILL, so that :func:`bench.signals.interrupt_once` marks the
    worker's run ``interrupted`` at its last checkpoint and releases its run folder's lock.
    """
    parent = parent_pid if parent_pid is not None else os.getppid()
    _prctl_pdeathsig(signal.SIGTERM)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(POLL_S)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(GRACE_S)
        os.kill(os.getpid(), signal.SIGKILL)

    if os.getppid() != parent:  # died before prctl was armed
        os.kill(os.getpid(), signal.SIGTERM)
    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()
