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
``--seeds-per-trial K`` trains K seeds in K threads of the worker process.
Each seed's ``on_eval`` hook waits at a barrier until every seed has reached the
same evaluation; the last one to arrive aggregates, reports to Optuna and asks
``should_prune``; all K then continue or stop together.  Threads (not
processes) because the trial object lives in this process, a worker is meant
to use one core (1 torch thread; parallelism comes from ``--workers``), and
SB3/gymnasium release nothing worth a second process per seed.  Wall time is
about K times one seed, as with sequential training, but pruning decisions see
all seeds at every step.
"""

from __future__ import annotations

import shutil
import threading
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from bench import __version__
from bench.config import RunSpec
from bench.tune.space import Space, suggest
from bench.tune.storage import worker_identity


class TrialError(Exception):
    """A trial raised a real error (not divergence): it is FAILED, the study goes on."""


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

    def trial_dir(self, number: int) -> Path:
        return Path(self.out) / self.env / self.algo / f"tune-{self.study_name}" / f"trial{number}"


def aggregate(per_seed: list[np.ndarray], how: str) -> float:
    """Mean over seeds of each seed's mean return, or IQM of all episodes pooled."""
    if how == "iqm":
        from scipy.stats import trim_mean

        return float(trim_mean(np.concatenate(per_seed), 0.25))
    return float(np.mean([np.mean(r) for r in per_seed]))


class Lockstep:
    """Synchronise K seeds' evaluations; report the aggregate to ``report(step, value) -> stop?``."""

    def __init__(self, k: int, how: str, window: int, report: Callable[[int, float], bool]):
        self.k, self.how, self.window, self.report = k, how, window, report
        self.cond = threading.Condition()
        self.pending: dict[int, dict[int, np.ndarray]] = {}   # eval index -> seed -> returns
        self.decided: dict[int, bool] = {}                    # eval index -> continue?
        self.history: list[tuple[int, float]] = []            # (step, aggregate)
        self.values: list[tuple[int, float]] = []             # (step, intermediate value)
        self.counts = [0] * k
        self.finished: set[int] = set()
        self.abort = False

    def hook(self, i: int) -> Callable[[int, np.ndarray], bool]:
        def on_eval(step: int, returns: np.ndarray) -> bool:
            return self._arrive(i, step, np.asarray(returns, dtype=float))

        return on_eval

    def _arrive(self, i: int, step: int, returns: np.ndarray) -> bool:
        with self.cond:
            n = self.counts[i]
            self.counts[i] += 1
            self.pending.setdefault(n, {})[i] = (step, returns)
            self._maybe_decide(n)
            while n not in self.decided and not self.abort:
                self.cond.wait(timeout=1.0)
            return self.decided.get(n, False) and not self.abort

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
        stop = bool(self.report(step, value)) if np.isfinite(value) else True
        self.decided[n] = not stop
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


def run_seeds(settings: TuneSettings, hp: dict[str, Any], number: int,
              report: Callable[[int, float], bool], train_fn=None) -> tuple[Lockstep, list[dict], list]:
    """Train every seed of a trial in lockstep; return (lockstep, per-seed info, errors)."""
    if train_fn is None:
        from bench.train import train as train_fn
    k = len(settings.seeds)
    lock = Lockstep(k, settings.aggregate, settings.window, report)
    infos: list[dict] = [{} for _ in range(k)]
    errors: list[tuple[int, BaseException]] = []

    def one(i: int, seed: int) -> None:
        spec = RunSpec(env=settings.env, algo=settings.algo, seed=seed, timesteps=settings.timesteps,
                       preset=settings.preset, overrides=dict(hp), out=Path(settings.out),
                       eval_freq=settings.eval_freq, eval_episodes=settings.eval_episodes,
                       checkpoint_freq=settings.timesteps + 1, force=True, progress=False, torch_threads=1)
        run_dir = settings.trial_dir(number) / f"seed{seed}"
        try:
            result = train_fn(spec, run_dir=run_dir, on_eval=lock.hook(i),
                              extra_manifest={"tune": {"study": settings.study_name, "trial": number}})
            infos[i] = {"run_dir": str(result.run_dir), "status": result.manifest.get("status"),
                        "steps_done": result.manifest.get("steps_done")}
        except BaseException as exc:  # noqa: BLE001 - re-raised by the caller
            errors.append((i, exc))
            infos[i] = {"run_dir": str(run_dir), "status": "failed", "error": _reason(exc)}
            lock.stop_all()
        finally:
            lock.done(i)
            if not settings.keep_checkpoints:
                shutil.rmtree(run_dir / "checkpoints", ignore_errors=True)

    if k == 1:
        one(0, settings.seeds[0])
    else:
        threads = [threading.Thread(target=one, args=(i, s), name=f"seed{s}", daemon=True)
                   for i, s in enumerate(settings.seeds)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    return lock, infos, errors


def make_objective(settings: TuneSettings, space: Space, train_fn=None):
    """The Optuna objective for ``settings`` and ``space``."""
    import optuna

    from bench.errors import UserError

    def objective(trial: optuna.Trial) -> float:
        for key, value in {**worker_identity(), "suite_version": __version__, "seeds": settings.seeds,
                           "run_dir": str(settings.trial_dir(trial.number))}.items():
            trial.set_user_attr(key, value)
        hp = suggest(trial, space, settings.base_hp)
        trial.set_user_attr("hyperparams", hp)

        def report(step: int, value: float) -> bool:
            trial.report(value, step)
            # the final evaluation ends training anyway: a trial that got there is complete
            return step < settings.timesteps and trial.should_prune()

        lock, infos, errors = run_seeds(settings, hp, trial.number, report, train_fn)
        trial.set_user_attr("seed_runs", infos)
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
            trial.set_user_attr("traceback", "".join(traceback.format_exception(exc))[-4000:])
            raise TrialError(_reason(exc)) from exc
        value = lock.objective
        if value is None:
            trial.set_user_attr("fail_reason", "no evaluation happened (is --eval-freq 0 or > --timesteps?)")
            raise TrialError("no evaluation happened")
        if not np.isfinite(value):
            trial.set_user_attr("prune_reason", f"diverged: objective is {value}")
            raise optuna.TrialPruned(f"diverged: objective is {value}")
        if any(i.get("status") == "stopped" for i in infos):
            step = lock.values[-1][0]
            trial.set_user_attr("prune_reason", f"pruned at step {step} (intermediate value {value:.4g})")
            raise optuna.TrialPruned(f"pruned at step {step}")
        return value

    return objective
