"""Where a trial's seeds train (:func:`run_seeds`): one spawned process per seed (:class:`SeedPool`,
started once per worker and reused by its trials, taking turns from one evaluation to the next), or
threads of this process for one seed and for ``train`` stand-ins in tests."""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import shutil
import threading
import traceback
from typing import Any, Callable

import numpy as np

from bench.paths import shown_path
from bench.signals import interrupt_once
from bench.tune.lockstep import Lockstep
from bench.tune.settings import SeedProcessDied, TrialError, TuneSettings


def error_reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc).strip() else ''}"[:500]


def _info(result, root) -> dict[str, Any]:
    return {"run_dir": shown_path(result.run_dir, root), "status": result.manifest.get("status"),
            "steps_done": result.manifest.get("steps_done")}


# ------------------------------------------------------------ one process per seed
def _seed_process(conn) -> None:
    """A seed process of :class:`SeedPool`: train one seed per job, reporting each evaluation and
    waiting for the verdict; the next job reuses the process (SB3 reseeds everything per model)."""
    interrupt_once()
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    from bench.train import train

    def on_eval(step: int, returns) -> bool:
        try:
            conn.send(("eval", int(step), np.asarray(returns, dtype=float)))
            return bool(conn.recv())
        except (EOFError, OSError):  # the tune worker is gone (stopped): this run is interrupted, not failed
            raise KeyboardInterrupt("the tune worker is gone") from None

    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        if job is False:  # this trial stopped before this seed's turn
            continue
        spec, run_dir, extra = job
        try:
            result = train(spec, run_dir=run_dir, on_eval=on_eval, extra_manifest=extra)
            conn.send(("done", _info(result, spec.out)))
        except (EOFError, BrokenPipeError, ConnectionResetError):
            return  # the parent is gone
        except BaseException as exc:  # noqa: BLE001 - sent to the parent, which re-raises it
            try:
                payload = pickle.dumps(exc)
                pickle.loads(payload)
            except Exception:  # noqa: BLE001 - an exception that does not pickle travels as text
                payload = None
            try:
                conn.send(("error", payload, error_reason(exc), traceback.format_exc()))
            except (BrokenPipeError, EOFError, OSError):
                return


def _remote_error(payload: bytes | None, reason: str, tb: str) -> BaseException:
    exc = pickle.loads(payload) if payload else TrialError(reason)
    exc.remote_traceback = tb  # type: ignore[attr-defined]
    return exc


class SeedPool:
    """K spawned seed processes (1 torch thread each), kept for the worker's next trials.

    Started once per worker rather than per trial: a start costs the imports of torch, SB3
    and the simulators (seconds).  A pool whose process died is closed and rebuilt."""

    _current: "SeedPool | None" = None

    def __init__(self, k: int):
        ctx = mp.get_context("spawn")
        self.procs, self.conns = [], []
        for i in range(k):
            parent, child = ctx.Pipe()
            p = ctx.Process(target=_seed_process, args=(child,), name=f"tune-seed-process{i}", daemon=True)
            p.start()
            child.close()
            self.procs.append(p)
            self.conns.append(parent)
        self.healthy = True

    @classmethod
    def get(cls, k: int) -> "SeedPool":
        pool = cls._current
        if pool is None or len(pool.procs) != k or not pool.healthy or not all(p.is_alive() for p in pool.procs):
            if pool is not None:
                pool.close()
            pool = cls._current = SeedPool(k)
        return pool

    def close(self) -> None:
        for c in self.conns:
            try:
                c.send(None)
            except (BrokenPipeError, ConnectionResetError, OSError):
                pass
            c.close()
        for p in self.procs:
            p.join(timeout=10)
            if p.is_alive():
                p.kill()
                p.join()
        if SeedPool._current is self:
            SeedPool._current = None


def _run_in_processes(settings: TuneSettings, hp: dict[str, Any], number: int, lock: Lockstep,
                      infos: list[dict], errors: list) -> None:
    """The K seeds in the pool's processes, taking turns: each trains from one evaluation to the
    next, in seed order, so only one trains at a time."""
    k = len(settings.seeds)
    pool = SeedPool.get(k)
    extra = {"tune": {"study": settings.study_name, "trial": number}}
    jobs = [(settings.spec(seed, hp), settings.trial_dir(number) / f"seed{seed}", extra) for seed in settings.seeds]
    reply: list[Any] = list(jobs)  # the first message of a seed is its job, then the verdicts
    waiting = [0] * k
    started = [False] * k
    active = list(range(k))
    try:
        while active:
            for i in list(active):
                conn, proc = pool.conns[i], pool.procs[i]
                if lock.abort and not started[i]:  # a sibling failed before this seed's first turn
                    try:
                        conn.send(False)
                    except (BrokenPipeError, ConnectionResetError):
                        pool.healthy = False
                    active.remove(i)
                    infos[i] = {"run_dir": shown_path(jobs[i][1], settings.out), "status": "not started"}
                    lock.done(i)
                    continue
                started[i] = True
                try:
                    conn.send(reply[i])
                    msg = conn.recv()
                except (EOFError, BrokenPipeError, ConnectionResetError):
                    pool.healthy = False
                    proc.join(timeout=10)
                    died = SeedProcessDied(settings.seeds[i], proc.exitcode)
                    msg = ("error", pickle.dumps(died), str(died), "")
                if msg[0] == "eval":
                    waiting[i] = lock.arrive(i, msg[1], msg[2])
                    continue
                active.remove(i)
                if msg[0] == "done":
                    infos[i] = msg[1]
                else:
                    exc = _remote_error(*msg[1:])
                    errors.append((i, exc))
                    infos[i] = {"run_dir": shown_path(jobs[i][1], settings.out), "status": "failed", "error": error_reason(exc)}
                    lock.stop_all()
                lock.done(i)
            for i in active:
                reply[i] = lock.decision(waiting[i])
    except BaseException:
        pool.healthy = False  # interrupted mid-protocol: the processes' state is unknown
        pool.close()
        raise
    if not pool.healthy:
        pool.close()


def _run_in_threads(settings: TuneSettings, hp: dict[str, Any], number: int, lock: Lockstep,
                    infos: list[dict], errors: list, train_fn) -> None:
    """One thread per seed, in this process: only for ``train_fn`` stand-ins (tests) and K = 1."""

    def one(i: int, seed: int) -> None:
        run_dir = settings.trial_dir(number) / f"seed{seed}"
        try:
            result = train_fn(settings.spec(seed, hp), run_dir=run_dir, on_eval=lock.hook(i),
                              extra_manifest={"tune": {"study": settings.study_name, "trial": number}})
            infos[i] = _info(result, settings.out)
        except BaseException as exc:  # noqa: BLE001 - re-raised by the caller
            errors.append((i, exc))
            infos[i] = {"run_dir": shown_path(run_dir, settings.out), "status": "failed", "error": error_reason(exc)}
            lock.stop_all()
        finally:
            lock.done(i)

    if len(settings.seeds) == 1:
        one(0, settings.seeds[0])
        return
    threads = [threading.Thread(target=one, args=(i, s), name=f"seed{s}", daemon=True)
               for i, s in enumerate(settings.seeds)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def run_seeds(settings: TuneSettings, hp: dict[str, Any], number: int,
              report: Callable[[int, float], bool], train_fn=None) -> tuple[Lockstep, list[dict], list]:
    """Train every seed of a trial in lockstep; return (lockstep, per-seed info, errors).

    The real :func:`bench.train.train` runs in this process for one seed and in
    one spawned process per seed for several (see the module docstring);
    ``train_fn`` (a stand-in with train's signature, for tests) runs in threads.
    """
    k = len(settings.seeds)
    lock = Lockstep(k, settings.aggregate, settings.window, report, budget=settings.timesteps)
    infos: list[dict] = [{} for _ in range(k)]
    errors: list[tuple[int, BaseException]] = []
    try:
        if train_fn is None and k > 1:
            _run_in_processes(settings, hp, number, lock, infos, errors)
        else:
            if train_fn is None:
                from bench.train import train as train_fn
            _run_in_threads(settings, hp, number, lock, infos, errors, train_fn)
    finally:
        if not settings.keep_checkpoints:
            for seed in settings.seeds:
                shutil.rmtree(settings.trial_dir(number) / f"seed{seed}" / "checkpoints", ignore_errors=True)
    return lock, infos, errors
