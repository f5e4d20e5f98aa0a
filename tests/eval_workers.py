"""Evaluation worker targets for tests that run ``bench evaluate --workers`` in real processes
(:func:`bench.procs.run_jobs` starts each in a fresh interpreter, where no monkeypatch reaches):
set ``bench.evaluate.EVALUATE_JOB`` to ``"eval_workers:<name>"``.  Each registers the toy envs,
then runs the real :func:`bench.evaluate._evaluate_one` with one fault."""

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
