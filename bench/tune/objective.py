"""The objective: train a trial's seeds, report their aggregate, prune, score.

Objective (what Optuna maximises)
---------------------------------
At every periodic evaluation (deterministic policy, ``--eval-episodes`` episodes,
the same start states each time), each seed's score is the mean episode
return.  The seeds' scores are aggregated (``--aggregate``: mean over seeds, or
IQM over all episodes of all seeds) and the *intermediate value* reported to
Optuna at that step is the mean of the aggregate over the last
``--objective-window`` evaluations (default 3) up to that step.  The trial's
objective is the last intermediate value: the mean of the last 3 evaluations
at the end of training.  So neither pruning nor the final score rests on one
noisy evaluation.  The evaluation at step 0 (the untrained policy) is recorded
but neither reported nor averaged.

Seeds in lockstep
-----------------
``--seeds-per-trial K`` trains the K seeds in lockstep: each seed stops at every
evaluation until every seed has reached the same evaluation; the aggregate is
reported to Optuna, ``should_prune`` is asked once, and all K continue or stop
together.  With K >= 2 each seed trains in its own spawned process (1 torch
thread; :class:`SeedPool`, started once per worker and reused by its trials):
SB3 seeds the process-wide ``random`` / ``numpy`` / ``torch`` generators when it
builds a model, so seeds sharing a process would overwrite each other's random
state.  The seed processes take turns (only one trains at a time, from one
evaluation to the next), so a trial uses one core like a single seed, its
wall time is about K times one seed (plus the pool's start, once), and a
seed's curve is the one it gets when trained alone.

Every trial of a study trains for the same number of steps: the evaluation at
the budget (``--eval-freq`` divides ``--timesteps``) ends training there,
before rounding to whole rollouts would add up to a rollout more.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import shutil
import threading
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from bench import __version__
from bench.config import RunSpec
from bench.signals import interrupt_once
from bench.tune.space import Space, suggest
from bench.tune.storage import requeue_once, worker_identity


class TrialError(Exception):
    """A trial raised a real error (not divergence): it is FAILED, the study goes on."""


class SurplusTrial(TrialError):
    """The study's target was already covered by trials other workers started first."""


class SeedProcessDied(TrialError):
    """A seed's training process ended without a verdict: killed by a signal (``exitcode`` < 0:
    an interrupted session, the out-of-memory killer) or exited without one."""

    def __init__(self, seed: int, exitcode: int | None):
        super().__init__(f"seed {seed}'s process died (exit code {exitcode})")
        self.seed, self.exitcode = seed, exitcode

    def __reduce__(self):
        return type(self), (self.seed, self.exitcode)

    @property
    def by_signal(self) -> bool:
        return self.exitcode is not None and self.exitcode < 0


SURPLUS_ATTR = "surplus"


@dataclass
class TuneSettings:
    """Everything a trial needs besides its sampled hyperparameters."""

    algo: str
    env: str
    timesteps: int
    seeds: list[int]
    out: Path
    study_name: str
    preset: str = "tuned"
    eval_freq: int | None = None
    eval_episodes: int | None = None
    aggregate: str = "mean"
    window: int = 3
    keep_checkpoints: bool = False
    base_hp: dict[str, Any] = field(default_factory=dict)
    track: str | None = None  # --track mlflow: every trial run (and seed) logged (bench.track)
    tracking_uri: str | None = None

    def trial_dir(self, number: int) -> Path:
        return Path(self.out) / self.env / self.algo / f"tune-{self.study_name}" / f"trial{number}"

    def spec(self, seed: int, hp: dict[str, Any]) -> RunSpec:
        return RunSpec(env=self.env, algo=self.algo, seed=seed, timesteps=self.timesteps, preset=self.preset,
                       overrides=dict(hp), out=Path(self.out), eval_freq=self.eval_freq,
                       eval_episodes=self.eval_episodes, checkpoint_freq=0, checkpoint_minutes=0,
                       force=True, progress=False, torch_threads=1, track=self.track, tracking_uri=self.tracking_uri)


def aggregate(per_seed: list[np.ndarray], how: str) -> float:
    """Mean over seeds of each seed's mean return, or IQM of all episodes pooled."""
    if how == "iqm":
        from scipy.stats import trim_mean

        return float(trim_mean(np.concatenate(per_seed), 0.25))
    return float(np.mean([np.mean(r) for r in per_seed]))


class Lockstep:
    """Synchronise K seeds' evaluations; report the aggregate to ``report(step, value) -> prune?``.

    An evaluation at or past ``budget`` steps ends every seed (the trial is
    complete there, not pruned).  :meth:`arrive` records an evaluation without
    waiting (the process runner); :meth:`hook` is the waiting form for seeds
    in threads (test stand-ins of ``train``).
    """

    def __init__(self, k: int, how: str, window: int, report: Callable[[int, float], bool],
                 budget: int | None = None):
        self.k, self.how, self.window, self.report, self.budget = k, how, window, report, budget
        self.cond = threading.Condition()
        self.pending: dict[int, dict[int, tuple[int, np.ndarray]]] = {}  # eval index -> seed -> (step, returns)
        self.decided: dict[int, bool] = {}                    # eval index -> continue?
        self.history: list[tuple[int, float]] = []            # (step, aggregate)
        self.values: list[tuple[int, float]] = []             # (step, intermediate value)
        self.counts = [0] * k
        self.finished: set[int] = set()
        self.abort = False
        self.pruned_at: int | None = None

    def arrive(self, i: int, step: int, returns: np.ndarray) -> int:
        """Seed i reached an evaluation; returns its index (decided once every seed is there)."""
        with self.cond:
            n = self.counts[i]
            self.counts[i] += 1
            self.pending.setdefault(n, {})[i] = (int(step), np.asarray(returns, dtype=float))
            self._maybe_decide(n)
            return n

    def decision(self, n: int) -> bool:
        """Whether seeds at evaluation ``n`` continue (False also while undecided or aborted)."""
        return self.decided.get(n, False) and not self.abort

    def hook(self, i: int) -> Callable[[int, np.ndarray], bool]:
        def on_eval(step: int, returns: np.ndarray) -> bool:
            n = self.arrive(i, step, returns)
            with self.cond:
                while n not in self.decided and not self.abort:
                    self.cond.wait(timeout=1.0)
            return self.decision(n)

        return on_eval

    def _maybe_decide(self, n: int) -> None:
        """Decide evaluation n once every seed still training has reported it."""
        got = self.pending.get(n, {})
        waiting_for = set(range(self.k)) - set(got) - self.finished
        if n in self.decided or waiting_for or not got:
            return
        step = max(s for s, _ in got.values())
        agg = aggregate([r for _, r in got.values()], self.how)
        self.history.append((step, agg))
        if step == 0:
            # the untrained policy: the same in every trial with the same seeds and network, so it
            # says nothing about the hyperparameters, and as a trial's "best so far" it would shield
            # non-learning trials from the median pruner
            self.decided[n] = True
            self.cond.notify_all()
            return
        recent = [v for s, v in self.history if s > 0][-self.window:]
        value = float(np.mean(recent))
        self.values.append((step, value))
        at_budget = self.budget is not None and step >= self.budget
        prune = bool(self.report(step, value)) if np.isfinite(value) else True
        if prune and not at_budget:
            self.pruned_at = step
        self.decided[n] = not (prune or at_budget)
        self.cond.notify_all()

    def done(self, i: int) -> None:
        """Seed i finished (or failed): stop waiting for it."""
        with self.cond:
            self.finished.add(i)
            for n in list(self.pending):
                self._maybe_decide(n)
            self.cond.notify_all()

    def stop_all(self) -> None:
        with self.cond:
            self.abort = True
            self.cond.notify_all()

    @property
    def objective(self) -> float | None:
        return self.values[-1][1] if self.values else None


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc).strip() else ''}"[:500]


def _info(result) -> dict[str, Any]:
    return {"run_dir": str(result.run_dir), "status": result.manifest.get("status"),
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
            conn.send(("done", _info(result)))
        except (EOFError, BrokenPipeError, ConnectionResetError):
            return  # the parent is gone
        except BaseException as exc:  # noqa: BLE001 - sent to the parent, which re-raises it
            try:
                payload = pickle.dumps(exc)
                pickle.loads(payload)
            except Exception:  # noqa: BLE001 - an exception that does not pickle travels as text
                payload = None
            try:
                conn.send(("error", payload, _reason(exc), traceback.format_exc()))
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
                    infos[i] = {"run_dir": str(jobs[i][1]), "status": "not started"}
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
                    infos[i] = {"run_dir": str(jobs[i][1]), "status": "failed", "error": _reason(exc)}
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
            infos[i] = _info(result)
        except BaseException as exc:  # noqa: BLE001 - re-raised by the caller
            errors.append((i, exc))
            infos[i] = {"run_dir": str(run_dir), "status": "failed", "error": _reason(exc)}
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


def _check_not_surplus(trial, target: int | None) -> None:
    """Fail a trial that other workers' earlier trials already make unnecessary.

    Trial numbers are assigned atomically by the storage, so "fewer than
    ``target`` trials that are not FAILED come before mine" is a claim only
    ``target`` trials can win: several workers that start the last trial at
    the same moment cannot overshoot the target."""
    if target is None:
        return
    from optuna.trial import TrialState

    before = [t for t in trial.study.get_trials(deepcopy=False) if t.number < trial.number
              and t.state != TrialState.FAIL]
    if len(before) >= target:
        trial.set_user_attr(SURPLUS_ATTR, True)
        raise SurplusTrial(f"the study's {target} trials were already started by other workers")


def make_objective(settings: TuneSettings, space: Space, train_fn=None, target: int | None = None):
    """The Optuna objective for ``settings`` and ``space`` (``target``: the study's --trials)."""
    import optuna

    from bench.errors import UserError

    def objective(trial: optuna.Trial) -> float:
        _check_not_surplus(trial, target)
        for key, value in {**worker_identity(), "suite_version": __version__, "seeds": settings.seeds,
                           "run_dir": str(settings.trial_dir(trial.number))}.items():
            trial.set_user_attr(key, value)
        hp = suggest(trial, space, settings.base_hp)
        trial.set_user_attr("hyperparams", hp)

        def report(step: int, value: float) -> bool:
            trial.report(value, step)
            # the evaluation at the budget ends training anyway: a trial that got there is complete
            return step < settings.timesteps and trial.should_prune()

        lock, infos, errors = run_seeds(settings, hp, trial.number, report, train_fn)
        trial.set_user_attr("seed_runs", infos)
        trial.set_user_attr("steps", max((i.get("steps_done") or 0 for i in infos), default=0))
        trial.set_user_attr("evaluations", [[s, round(v, 6)] for s, v in lock.history])
        if errors:
            from bench.train import Diverged

            _, exc = errors[0]
            if isinstance(exc, UserError):
                trial.set_user_attr("fail_reason", f"UserError: {exc}")
                raise exc
            if isinstance(exc, Diverged):
                trial.set_user_attr("prune_reason", f"diverged: {exc}")
                raise optuna.TrialPruned(f"diverged: {exc}")
            if isinstance(exc, KeyboardInterrupt):
                raise exc
            trial.set_user_attr("fail_reason", _reason(exc))
            if isinstance(exc, SeedProcessDied) and exc.by_signal:
                if requeue_once(trial, f"seed process killed by signal {-exc.exitcode}"):
                    trial.set_user_attr("requeued", True)
            tb = getattr(exc, "remote_traceback", None) or "".join(traceback.format_exception(exc))
            trial.set_user_attr("traceback", tb[-4000:])
            raise TrialError(_reason(exc)) from exc
        value = lock.objective
        if value is None:
            trial.set_user_attr("fail_reason", "no evaluation happened (is --eval-freq 0 or > --timesteps?)")
            raise TrialError("no evaluation happened")
        if not np.isfinite(value):
            trial.set_user_attr("prune_reason", f"diverged: objective is {value}")
            raise optuna.TrialPruned(f"diverged: objective is {value}")
        if lock.pruned_at is not None:
            step = lock.pruned_at
            trial.set_user_attr("prune_reason", f"pruned at step {step} (intermediate value {value:.4g})")
            raise optuna.TrialPruned(f"pruned at step {step}")
        return value

    return objective
