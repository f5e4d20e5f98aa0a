"""Task targets for tests that run the suite's worker processes for real (:mod:`bench.procs`
starts each in a fresh interpreter, where no monkeypatch reaches): ``"worker_targets:<name>"``.

The evaluation ones (set ``bench.evaluate.EVALUATE_JOB`` to them) register the toy envs, then run
the real :func:`bench.evaluate._evaluate_one` with one fault."""

from __future__ import annotations

import errno
import os
import signal

import toy_env


def on_full_disk(*args):
    """``run_episodes`` meets a full disk (as a worker writing shared memory would)."""
    import bench.evaluate as E

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "shm/obs.npy")

    toy_env.register()
    original, E.run_episodes = E.run_episodes, full
    try:
        return E._evaluate_one(*args)
    finally:
        E.run_episodes = original


def dies_on_ppo_seed1(*args):
    """The worker of ``.../ppo/seed1`` is SIGKILLed (out of memory, say); the others evaluate."""
    import bench.evaluate as E

    toy_env.register()
    if args[-1].endswith("ppo/seed1"):
        os.kill(os.getpid(), signal.SIGKILL)
    return E._evaluate_one(*args)


def pid_or_die(die: bool) -> int:
    """This worker's PID, or a SIGKILL of this worker."""
    if die:
        os.kill(os.getpid(), signal.SIGKILL)
    return os.getpid()


def report_sigint(conn) -> None:
    """Send how this fresh process found SIGINT (a ``multiprocessing`` target: nothing ran before)."""
    conn.send(signal.getsignal(signal.SIGINT) == signal.SIG_IGN)
    conn.close()
