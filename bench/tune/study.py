"""Studies: create or load (checking they belong to this algo/env), and run workers.

``--trials N`` is the study's *total* target: a study is done when N trials are
COMPLETE or PRUNED.  Rerunning the same command continues an unfinished study
and does nothing for a finished one; pass a larger N to extend it.  FAILED
trials (errors, dead workers) do not count; a trial whose worker died is
retried with the same parameters (RDB heartbeats + RetryFailedTrialCallback, or
the journal's dead-process check).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
import zlib
from typing import Any

from bench import __version__
from bench.errors import BenchWarning, CommandFailed, UserError
from bench.signals import interrupt_once, stop_processes
from bench.tune.objective import SURPLUS_ATTR, TrialError, TuneSettings, make_objective
from bench.tune.space import Space
from bench.tune.storage import describe, fail_dead_local_trials, has_heartbeat, open_storage

# study user attributes that must match when a study is continued
IDENTITY_KEYS = ("algo", "env", "timesteps", "seeds_per_trial", "aggregate", "objective_window")
MAX_CONSECUTIVE_ERRORS = 3


def pruner_for(name: str, timesteps: int):
    import optuna

    if name == "median":
        # no pruning on the first 5 trials nor before a quarter of the budget
        return optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=timesteps // 4)
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=max(1, timesteps // 9), reduction_factor=3)
    if name == "none":
        return optuna.pruners.NopPruner()
    raise UserError(f"pruner must be median, halving or none, got '{name}'", settings=["pruner"])


def sampler_for(seed: int | None, n_existing: int, worker: int):
    """Multivariate TPE; the seed mixes in the study's size and the worker index so that
    resumed studies and parallel workers do not repeat each other's random start-up trials."""
    import optuna

    if seed is None:
        s = None
    elif n_existing == 0 and worker == 0:
        s = seed
    else:
        s = zlib.crc32(f"{seed}/{n_existing}/{worker}/{os.getpid()}".encode())
    return optuna.samplers.TPESampler(multivariate=True, group=True, constant_liar=True, seed=s,
                                      n_startup_trials=5)


def study_attrs(settings: TuneSettings, space: Space) -> dict[str, Any]:
    return {"algo": settings.algo, "env": settings.env, "timesteps": settings.timesteps,
            "seeds_per_trial": len(settings.seeds), "aggregate": settings.aggregate,
            "objective_window": settings.window, "seeds": settings.seeds, "preset": settings.preset,
            "eval_freq": settings.eval_freq, "eval_episodes": settings.eval_episodes,
            "objective": objective_text(settings), "space": space.to_dict(),
            "suite_version": __version__, "backend": settings.backend}


def objective_text(settings: TuneSettings) -> str:
    agg = "mean over seeds of the mean episode return" if settings.aggregate == "mean" else \
        "IQM of all episodes of all seeds"
    return (f"mean over the last {settings.window} evaluations of the {agg} "
            f"({len(settings.seeds)} seed(s), deterministic evaluation)")


def open_study(url: str | None, name: str, settings: TuneSettings | None, space: Space | None,
               pruner=None, sampler=None, heartbeat_s: int = 30, create: bool = True, flag=str):
    """Load study ``name`` (creating it if ``create``); UserError if it belongs to another algo/env
    (:func:`check_identity`, whose advice names each setting as ``flag(name)``)."""
    import optuna

    storage = open_storage(url, heartbeat_s)
    try:
        study = optuna.load_study(study_name=name, storage=storage, pruner=pruner, sampler=sampler)
    except KeyError:
        if not create:
            names = [s.study_name for s in optuna.get_all_study_summaries(storage, include_best_trial=False)]
            raise UserError(f"no study '{name}' in {describe(url)}; studies there: "
                            f"{', '.join(names) or 'none'}") from None
        study = optuna.create_study(study_name=name, storage=storage, direction="maximize",
                                    pruner=pruner, sampler=sampler, load_if_exists=True)
        if not study.user_attrs:
            _set_attrs(study, settings, space)
    if settings is not None:
        if IDENTITY_KEYS[-1] not in study.user_attrs and not study.get_trials(deepcopy=False):
            # another worker may have created the study a moment ago and be writing its attributes
            for _ in range(20):
                time.sleep(0.5)
                if IDENTITY_KEYS[-1] in study.user_attrs:
                    break
            else:
                if create:  # an empty study without attributes: adopt it
                    _set_attrs(study, settings, space)
        check_identity(study, settings, url, flag)
    return study


def _set_attrs(study, settings: TuneSettings, space: Space) -> None:
    attrs = study_attrs(settings, space)
    for key in ("space", "objective", "suite_version", "seeds", "preset", "eval_freq", "eval_episodes", "backend",
                *IDENTITY_KEYS):  # identity last: a study with them is complete
        study.set_user_attr(key, attrs[key])


def check_identity(study, settings: TuneSettings, url: str | None, flag=str) -> None:
    """UserError unless ``study`` was made by bench tune for ``settings``' identity; the message names the
    study's attribute that differs and advises the setting to change as ``flag(name)`` (default: the
    setting's name; ``bench tune`` passes its flags)."""
    want = {"algo": settings.algo, "env": settings.env, "timesteps": settings.timesteps,
            "seeds_per_trial": len(settings.seeds), "aggregate": settings.aggregate,
            "objective_window": settings.window}
    have = study.user_attrs
    if any(key not in have for key in IDENTITY_KEYS):
        raise UserError(f"study '{study.study_name}' in {describe(url)} was not made by bench tune "
                        f"(no algo/env attributes); choose another {flag('study_name')}")
    if study_backend(study) != settings.backend:  # studies made before backend was a setting: sb3
        raise UserError(f"study '{study.study_name}' in {describe(url)} was tuned with {flag('backend')} "
                        f"{study_backend(study)}, not {settings.backend}; pass {flag('backend')} "
                        f"{study_backend(study)} to continue it, or another {flag('study_name')}")
    for key in IDENTITY_KEYS:
        if have[key] != want[key]:
            raise UserError(f"study '{study.study_name}' in {describe(url)} exists for {key} {have[key]!r}, "
                            f"not {want[key]!r}; use {flag(key)} {have[key]} to continue it, or another "
                            f"{flag('study_name')}")


def study_backend(study) -> str:
    """The backend a study's trials train with (``sb3`` for studies made before ``--backend``)."""
    return str(study.user_attrs.get("backend") or "sb3")


def best_trial(study):
    """The study's COMPLETE trial with the highest value, or None before one completes."""
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    return max(done, key=lambda t: t.value) if done else None


def counts(study) -> dict[str, int]:
    """Trials per state; FAILED trials that were only surplus (see objective) count as SURPLUS, not FAIL."""
    from optuna.trial import TrialState

    out = {s.name: 0 for s in TrialState}
    out["SURPLUS"] = 0
    for t in study.get_trials(deepcopy=False):
        surplus = t.state == TrialState.FAIL and t.user_attrs.get(SURPLUS_ATTR)
        out["SURPLUS" if surplus else t.state.name] += 1
    return out


def trial_line(t, worker: int | None = None) -> str:
    """One console line for a finished trial: number, value or pruned, steps, wall time."""
    state = t.state.name.lower()
    value = f"value {t.value:.4g}" if t.value is not None else (
        f"pruned at {max(t.intermediate_values)}" if state == "pruned" and t.intermediate_values else state)
    if state == "fail":
        value = "failed"
    wall = f"{t.duration.total_seconds():.1f} s" if t.duration else "-"
    why = t.user_attrs.get("prune_reason") or t.user_attrs.get("fail_reason") or ""
    who = f"[worker {worker}] " if worker is not None else ""
    again = "; re-queued with the same parameters" if t.user_attrs.get("requeued") else ""
    return (f"{who}trial {t.number}: {value}, {t.user_attrs.get('steps', 0)} steps, {wall}"
            + (f" ({why}{again})" if why and state != "complete" else ""))


class _OwnFailures:
    """Logging filter: drop Optuna's warning (with traceback) for trials the suite already reports.

    A caught :class:`TrialError` gets the suite's own console line and its traceback is stored in
    the trial's ``traceback`` attribute; a surplus trial is no failure at all."""

    def filter(self, record) -> bool:
        msg = record.getMessage()
        return not ("failed with" in msg and ("SurplusTrial(" in msg or "TrialError(" in msg))


_FILTER = _OwnFailures()


def run_worker(url: str | None, settings: TuneSettings, space: Space, n_trials: int, pruner_name: str,
               seed: int | None, worker: int = 0, heartbeat_s: int = 30, train_fn=None,
               log=print, quiet: bool = False) -> dict[str, int]:
    """Run trials until the study holds ``n_trials`` COMPLETE+PRUNED trials. Returns what this worker did."""
    import optuna

    import warnings

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    import logging

    optimize_logger = logging.getLogger("optuna.study._optimize")
    if _FILTER not in optimize_logger.filters:
        optimize_logger.addFilter(_FILTER)
    study = open_study(url, settings.study_name, settings, space, pruner_for(pruner_name, settings.timesteps),
                       heartbeat_s=heartbeat_s)
    study.sampler = sampler_for(seed, len(study.get_trials(deepcopy=False)), worker)
    objective = make_objective(settings, space, train_fn, target=n_trials)
    say = (lambda msg: None) if quiet else log
    heartbeat = has_heartbeat(study._storage)
    done = {"COMPLETE": 0, "PRUNED": 0, "FAIL": 0}
    errors_in_a_row = 0
    waited = 0.0
    while True:
        if not heartbeat:
            for number in fail_dead_local_trials(study):
                say(f"[worker {worker}] trial {number}: its worker died; marked FAIL and re-queued")
        else:
            optuna.storages.fail_stale_trials(study)
        c = counts(study)
        finished = c["COMPLETE"] + c["PRUNED"]
        if finished >= n_trials:
            break
        if finished + c["RUNNING"] >= n_trials and c["WAITING"] == 0:
            # the last trials are running elsewhere: wait for them to finish or to die
            if waited == 0:
                say(f"[worker {worker}] waiting for {c['RUNNING']} trial(s) running in other workers")
            time.sleep(min(5.0, max(0.5, heartbeat_s / 4)))
            waited += 1
            continue
        waited = 0.0
        trial_holder: list = []

        def capture(study_, frozen):
            trial_holder.append(frozen)

        study.optimize(objective, n_trials=1, catch=(TrialError,), callbacks=[capture], gc_after_trial=True)
        t = trial_holder[-1] if trial_holder else None
        if t is None:
            continue
        if t.user_attrs.get(SURPLUS_ATTR):
            say(f"[worker {worker}] trial {t.number}: not run, the study's {n_trials} trials were started "
                f"by other workers first")
            continue
        state = t.state.name
        done[state] = done.get(state, 0) + 1
        say(trial_line(t, worker))
        if state == "FAIL" and "fail_reason" in t.user_attrs:
            errors_in_a_row += 1
            if errors_in_a_row >= MAX_CONSECUTIVE_ERRORS:
                raise UserError(f"{errors_in_a_row} trials in a row raised errors (last: "
                                f"{t.user_attrs['fail_reason']}); this looks like a bug or a bad setting, "
                                f"not bad hyperparameters: fix it and rerun to continue the study")
        else:
            errors_in_a_row = 0
    return done


def _worker_main(kwargs: dict[str, Any], queue) -> None:
    interrupt_once()
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    try:
        done = run_worker(**kwargs, log=lambda msg: print(msg, flush=True))
        queue.put((kwargs["worker"], done, None))
    except UserError as exc:
        queue.put((kwargs["worker"], None, str(exc)))
    except BaseException as exc:  # noqa: BLE001 - reported by the parent
        queue.put((kwargs["worker"], None, f"{type(exc).__name__}: {exc}"))


def run_workers(workers: int, **kwargs: Any) -> dict[str, int]:
    """``workers`` processes (spawned, 1 torch thread each) share the study."""
    if workers == 1:
        return run_worker(**kwargs)
    kwargs.pop("log", None)
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    procs = []
    for w in range(workers):
        p = ctx.Process(target=_worker_main, args=({**kwargs, "worker": w}, queue), name=f"tune-worker{w}")
        p.start()
        procs.append(p)
    import queue as queue_mod

    total: dict[str, int] = {}
    errors, died = [], []
    reported: set[int] = set()
    try:
        while len(reported) < len(procs):
            try:
                w, done, err = queue.get(timeout=2.0)
            except queue_mod.Empty:
                for w, p in enumerate(procs):  # a worker killed hard never reports: do not wait for it
                    if w not in reported and not p.is_alive() and p.exitcode not in (0, None):
                        reported.add(w)
                        died.append(f"worker {w} died (exit code {p.exitcode})")
                continue
            reported.add(w)
            if err:
                errors.append(f"worker {w}: {err}")
            for k, v in (done or {}).items():
                total[k] = total.get(k, 0) + v
    except BaseException:  # Ctrl-C, SIGTERM: the workers stop with us (their trials end FAIL, retried)
        stop_processes(procs)
        raise
    for p in procs:
        p.join()
    if errors:  # a worker's own error (a bad setting, trials failing in a row): as it said it
        raise UserError("; ".join(errors + died))
    if died:  # killed from outside: no fault of the input; nothing lost if the study is complete
        if _study_complete(kwargs):
            import warnings

            warnings.warn(f"{'; '.join(died)} after the study reached its {kwargs['n_trials']} trials; "
                          f"nothing is missing", BenchWarning, stacklevel=2)
            return total
        raise CommandFailed(f"{'; '.join(died)}; rerun the command to continue the study (its trial is retried)")
    return total


def _study_complete(kwargs: dict[str, Any]) -> bool:
    """Whether the workers' study holds its ``n_trials`` COMPLETE + PRUNED trials."""
    study = open_study(kwargs.get("url"), kwargs["settings"].study_name, None, None,
                       heartbeat_s=kwargs.get("heartbeat_s", 30), create=False)
    c = counts(study)
    return c["COMPLETE"] + c["PRUNED"] >= kwargs["n_trials"]
