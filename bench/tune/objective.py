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

Modules: :mod:`~bench.tune.settings` (TuneSettings, trial errors), :mod:`~bench.tune.lockstep` and
:mod:`~bench.tune.seeds` (where the seeds train); this module is the Optuna glue, and the names
below stay importable from it.
"""

from __future__ import annotations

import traceback

import numpy as np

from bench import __version__
from bench.paths import shown_path
from bench.tune.lockstep import Lockstep, aggregate  # noqa: F401 (re-exported)
from bench.tune.seeds import SeedPool, error_reason, run_seeds  # noqa: F401 (SeedPool: re-exported)
from bench.tune.settings import (SURPLUS_ATTR, SeedProcessDied, SurplusTrial, TrialError,  # noqa: F401
                                 TuneSettings)
from bench.tune.space import Space, suggest
from bench.tune.storage import requeue_once, worker_identity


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
                           "run_dir": shown_path(settings.trial_dir(trial.number), settings.out)}.items():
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
            trial.set_user_attr("fail_reason", error_reason(exc))
            if isinstance(exc, SeedProcessDied) and exc.by_signal:
                if requeue_once(trial, f"seed process killed by signal {-exc.exitcode}"):
                    trial.set_user_attr("requeued", True)
            tb = getattr(exc, "remote_traceback", None) or "".join(traceback.format_exception(exc))
            trial.set_user_attr("traceback", tb[-4000:])
            raise TrialError(error_reason(exc)) from exc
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
