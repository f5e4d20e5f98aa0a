"""The local engine: one spawn process per task, at most W alive, 1 torch thread each.

A process per task (not a shared ``ProcessPoolExecutor``) is what makes a dead
worker cost only its own task: when a worker is killed (SIGKILL, out of memory)
its task ends with ``worker died (signal N)`` and every other task goes on,
where a broken executor pool would fail them all.  The scheduling loop (start
up to W processes, wait on their pipes and sentinels) is ours; the processes
are :mod:`multiprocessing`'s.

Also here: ``parse_seeds`` and ``train_specs`` / ``train_many`` (``bench train
--seeds``), re-exported by :mod:`bench.train`.
"""

from __future__ import annotations

import importlib
import os
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Callable

from bench.errors import UserError, failure_line
from bench.lock import die_with_parent
from bench.signals import interrupt_once, stop_processes


def parse_seeds(text: str, name: str = "seeds", unique: bool = False) -> list[int]:
    """``"0-4"`` -> [0..4]; ``"0,3,7"``; ``"2"``.  ``name`` names the input in errors; ``unique``:
    a seed named twice is an error (a grid), else the seeds are deduplicated (``bench train``)."""
    seeds: list[int] = []
    try:
        for part in str(text).split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds.extend(range(lo, hi + 1))
            elif part:
                seeds.append(int(part))
    except ValueError:
        raise UserError(f"{name} must look like 0-4 or 0,2,5, got '{text}'", settings=[name]) from None
    if not seeds or min(seeds) < 0:
        raise UserError(f"{name} must name non-negative seeds, got '{text}'", settings=[name])
    twice = sorted({s for s in seeds if seeds.count(s) > 1})
    if unique and twice:
        raise UserError(f"{name} names seed {twice[0]} more than once ('{text}'); name each seed once",
                        settings=[name])
    return sorted(set(seeds))


# ------------------------------------------------------------------- the engine
@dataclass
class Job:
    """``target`` (``"module:function"``) called with ``args`` in a fresh process."""

    key: Any
    target: str
    args: tuple = ()
    attempt: int = 1
    data: dict[str, Any] = field(default_factory=dict)


def _child(target: str, args: tuple, conn, parent_pid: int | None = None) -> None:
    interrupt_once()
    die_with_parent(parent_pid)  # a SIGKILLed driver leaves no worker training on its own
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    try:
        module, _, name = target.partition(":")
        result = getattr(importlib.import_module(module), name)(*args)
        message = ("ok", result)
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
    """The child inherits 1-thread BLAS/OpenMP settings; the parent's environment is restored."""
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


def run_jobs(jobs: list[Job], workers: int, on_done: Callable[[Job, bool, Any], "Job | None"],
             on_start: Callable[[Job], None] | None = None, on_tick: Callable[[list[Job]], None] | None = None,
             tick: float = 2.0) -> None:
    """Run every job, ``workers`` processes at a time.

    ``on_done(job, ok, payload)`` gets the result (``ok``) or the error text,
    ``worker died (signal 9)`` included; it may return a job to run again (a
    retry).  ``on_tick(running_jobs)`` is called about every ``tick`` seconds.
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait

    if workers < 1:
        raise UserError(f"workers must be >= 1, got {workers}", settings=["workers"])
    ctx = mp.get_context("spawn")
    pending = list(jobs)
    alive: dict[int, tuple[Job, Any, Any, list]] = {}  # sentinel -> (job, process, conn, [message])
    try:
        while pending or alive:
            while pending and len(alive) < workers:
                job = pending.pop(0)
                parent, child = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child, args=(job.target, job.args, child, os.getpid()), daemon=False)
                with _one_thread_env():  # before the child imports numpy/torch (spawn re-imports __main__)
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
    finally:  # only on an exception (Ctrl-C, SIGTERM): no worker is left training on its own
        stop_processes([entry[1] for entry in alive.values()])


# ----------------------------------------------------------------- bench train --seeds
def _train_one(spec) -> dict[str, Any]:
    from bench.train import train

    return train(spec).manifest


def train_many(spec, seeds: list[int], workers: int) -> list[tuple[int, str, dict | None, str | None]]:
    """Train ``spec`` for each seed, ``workers`` processes at a time (1 torch thread each)."""
    return train_specs([replace(spec, seed=s) for s in seeds], workers)


def train_specs(specs: list, workers: int) -> list[tuple[int, str, dict | None, str | None]]:
    """Train every spec, ``workers`` processes at a time; failures are reported, not fatal.

    Every spec is validated (names, hyperparameters, existing folders) before any
    process starts, so bad input fails at once with nothing written.  A worker
    that dies fails only its own run, with the reason in its manifest.
    Returns ``(seed, run_dir, manifest or None, error or None)`` per spec.
    """
    from bench.grid.state import mark_failed
    from bench.preflight import check_spec
    from bench.runfolder import RunFolder
    from bench.train import run_dir_for

    if workers < 1:
        raise UserError(f"workers must be >= 1, got {workers}", settings=["workers"])
    specs = [replace(s, progress=s.progress and workers == 1,
                     torch_threads=1 if workers > 1 else s.torch_threads) for s in specs]
    for s in specs:
        check_spec(s)
        RunFolder(run_dir_for(s)).check_new(s.resume, s.force)
    results: list[tuple[int, str, dict | None, str | None]] = []

    def report(spec, manifest, err) -> None:
        rd = run_dir_for(spec)
        results.append((spec.seed, str(rd), manifest, err))
        if len(specs) == 1 and workers == 1:
            return
        tag = f"{spec.env} {spec.algo} seed {spec.seed}"
        if err:
            print(f"{tag}: FAILED {err}", flush=True)
        else:
            print(f"{tag}: {manifest['status']} {manifest['steps_done']} steps in "
                  f"{manifest['wall_time_s']:.1f} s -> {rd}", flush=True)

    if workers == 1:
        for s in specs:
            try:
                report(s, _train_one(s), None)
            except Exception as exc:  # noqa: BLE001 - reported per seed, the others go on
                report(s, None, failure_line(exc))
        return results

    def done(job: Job, ok: bool, payload: Any) -> None:
        spec = job.args[0]
        if not ok and payload.startswith("worker "):
            mark_failed(run_dir_for(spec), spec, payload)
        report(spec, payload if ok else None, None if ok else payload)

    run_jobs([Job(i, "bench.grid.pool:_train_one", (s,)) for i, s in enumerate(specs)], workers, done)
    return results
