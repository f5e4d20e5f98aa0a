"""bench.procs, the one process runner: fresh or reused workers, a killed worker fails only its own
task, workers start with SIGINT ignored while the driver's Ctrl-C is kept (bench.signals)."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time

import pytest
import worker_targets  # tests/worker_targets.py

from bench.procs import Job, run_jobs
from bench.signals import starting_worker


def _run(jobs, workers, **kw):
    done = {}
    run_jobs(jobs, workers, lambda job, ok, payload: done.__setitem__(job.key, (ok, payload)), **kw)
    return done


@pytest.mark.parametrize("reuse", [False, True])
def test_workers_run_every_task_fresh_or_reused_and_a_killed_one_fails_only_its_task(reuse):
    dies = {2}
    done = _run([Job(i, "worker_targets:pid_or_die", (i in dies,)) for i in range(6)], 2, reuse=reuse)
    assert sorted(done) == list(range(6))
    assert done[2] == (False, f"worker died (signal {signal.SIGKILL})")
    pids = {payload for key, (ok, payload) in done.items() if key not in dies}
    assert all(done[k][0] for k in done if k not in dies) and os.getpid() not in pids
    # fresh: one process per task; reused: the two workers, and the one that replaced the killed one
    assert len(pids) == 5 if not reuse else 2 <= len(pids) <= 3


def test_one_worker_in_process_runs_here_with_one_line_failures():
    done = _run([Job(0, "os:getpid"), Job(1, "os:no_such_function")], 1, in_process=True)
    assert done[0] == (True, os.getpid())
    assert done[1] == (False, "AttributeError: module 'os' has no attribute 'no_such_function'")


def test_a_worker_starts_with_sigint_ignored_and_the_drivers_ctrl_c_is_kept(request):
    """While a worker starts, Ctrl-C reaches only its driver (no traceback from a half-imported
    worker), and the driver's own Ctrl-C of that moment is delivered just after, not lost."""
    # Python's own handler, whatever an earlier in-process test left installed (interrupt_once's
    # handler marks a run interrupted instead of raising, and the test then failed by order)
    earlier = signal.signal(signal.SIGINT, signal.default_int_handler)
    request.addfinalizer(lambda: signal.signal(signal.SIGINT, earlier))
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=worker_targets.report_sigint, args=(child,))
    reached_the_end = False
    with pytest.raises(KeyboardInterrupt):
        with starting_worker():
            proc.start()
            # to the main thread (as a terminal's Ctrl-C reaches a driver without other threads): a
            # process-directed kill may go to another thread of pytest's process, where it is ignored
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)  # held back until the block ends
            time.sleep(0.2)  # a Ctrl-C not held back would interrupt here
            reached_the_end = True
    assert reached_the_end
    assert parent.recv() is True  # the worker found SIGINT ignored
    proc.join(30)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the driver's handler is back
