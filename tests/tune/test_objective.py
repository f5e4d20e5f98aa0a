"""Objective, lockstep seeds, pruning and failure handling, with a fake train() (no RL)."""

from __future__ import annotations

import re
import threading
from pathlib import Path

import numpy as np
import optuna
import pytest

from bench.errors import UserError
from bench.train import Diverged, TrainResult
from bench.tune.objective import Lockstep, TuneSettings, aggregate
from bench.tune.space import load_space
from bench.tune.study import counts, open_study, run_worker


def fake_train(behaviour=None, steps=(0, 100, 200, 300, 400)):
    """A train() stand-in: returns = seed + step/100, or what ``behaviour(trial, seed)`` says."""
    calls = []

    def train(spec, *, run_dir=None, on_eval=None, extra_manifest=None):
        trial = int(re.search(r"trial(\d+)", str(run_dir)).group(1))
        calls.append((trial, spec.seed, threading.current_thread().name))
        kind = behaviour(trial, spec.seed) if behaviour else None
        if kind == "error":
            raise RuntimeError("simulated bug in a trial")
        stopped = False
        for s in steps:
            if kind == "diverge" and s == 200:
                raise Diverged("loss is NaN at step 200")
            r = np.array([np.nan]) if kind == "nan" else np.array([spec.seed + s / 100, spec.seed + s / 100 + 2])
            if on_eval(s, r) is False:
                stopped = True
                break
        Path(run_dir).mkdir(parents=True, exist_ok=True)
        return TrainResult(Path(run_dir), {"status": "stopped" if stopped else "complete", "steps_done": s},
                           None, stopped)

    train.calls = calls
    return train


def settings(tmp_path, seeds=(0,), name="s", timesteps=400):
    return TuneSettings(algo="ppo", env="Pendulum-v1", timesteps=timesteps, seeds=list(seeds), out=tmp_path / "r",
                        study_name=name, eval_freq=100, eval_episodes=2, base_hp={"n_envs": 1})


def test_aggregates():
    per_seed = [np.array([1.0, 3.0]), np.array([10.0, 10.0])]
    assert aggregate(per_seed, "mean") == pytest.approx(6.0)
    pooled = [np.arange(8.0)]
    assert aggregate(pooled, "iqm") == pytest.approx(3.5)  # mean of 2..5


def test_lockstep_reports_window_mean_of_seed_aggregate():
    reported = []
    lock = Lockstep(2, "mean", 3, lambda step, v: reported.append((step, v)) or False)
    threads = [threading.Thread(target=lambda i=i: [lock.hook(i)(s, np.array([i * 10 + s])) for s in (0, 1, 2, 3)])
               for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # aggregate at step s = mean(s, 10 + s) = 5 + s; value = mean of the last 3 aggregates after step 0
    assert [s for s, _ in reported] == [1, 2, 3]
    assert [v for _, v in reported] == pytest.approx([6.0, 6.5, 7.0])
    assert lock.objective == pytest.approx(7.0)
    assert lock.history[0] == (0, 5.0)  # step 0 is recorded, not reported


def test_study_objective_is_mean_of_last_three_evaluations(tmp_path):
    train = fake_train()
    url = str(tmp_path / "s.journal")
    done = run_worker(url, settings(tmp_path, seeds=(0, 1)), load_space("ppo"), 3, "none", 0, train_fn=train)
    assert done["COMPLETE"] == 3
    study = optuna.load_study(study_name="s", storage=open_study(url, "s", None, None)._storage)
    t = study.trials[0]
    # seed k returns mean k + s/100 + 1; mean over seeds 0, 1 = s/100 + 1.5; last three steps 200..400
    assert t.value == pytest.approx(np.mean([3.5, 4.5, 5.5]))
    assert 0 not in t.intermediate_values and t.intermediate_values[100] == pytest.approx(2.5)
    assert t.user_attrs["seeds"] == [0, 1] and t.user_attrs["suite_version"] == "0.1.0"
    assert t.user_attrs["run_dir"].endswith("tune-s/trial0")
    assert {c[1] for c in train.calls} == {0, 1} and len(train.calls) == 6  # 3 trials x 2 seeds
    assert len({c[2] for c in train.calls}) == 2  # one thread per seed


def test_errors_fail_nan_prunes_and_the_study_goes_on(tmp_path):
    plan = {1: "error", 2: "diverge", 3: "nan"}
    train = fake_train(lambda trial, seed: plan.get(trial) if seed == 1 else None)
    url = str(tmp_path / "s.journal")
    logs = []
    done = run_worker(url, settings(tmp_path, seeds=(0, 1)), load_space("ppo"), 4, "none", 0, train_fn=train,
                      log=logs.append)
    study = open_study(url, "s", None, None)
    by = {t.number: t for t in study.trials}
    assert by[1].state.name == "FAIL"
    assert by[1].user_attrs["fail_reason"] == "RuntimeError: simulated bug in a trial"
    assert "Traceback" in by[1].user_attrs["traceback"]
    assert by[2].state.name == "PRUNED"
    assert by[2].user_attrs["prune_reason"] == "diverged: loss is NaN at step 200"
    assert by[3].state.name == "PRUNED" and "diverged" in by[3].user_attrs["prune_reason"]
    assert counts(study)["COMPLETE"] + counts(study)["PRUNED"] == 4 and done["FAIL"] == 1
    assert any("trial 1: fail" in m and "simulated bug" in m for m in logs)
    # the failed seed stopped its sibling: seed 0 of trial 2 saw no more than step 200's evaluation
    assert by[2].intermediate_values and max(by[2].intermediate_values) <= 200


@pytest.mark.parametrize("exitcode, requeued", [(-15, True), (1, False)])
def test_a_seed_process_killed_by_a_signal_is_requeued_once(tmp_path, exitcode, requeued):
    """A seed process killed from outside (a session's end: -15, the OOM killer: -9) says nothing
    about the hyperparameters: the trial FAILs and its parameters are queued again, once; a second
    kill of the same settings stays FAILED.  A process that exits on its own (code 1) is not re-queued."""
    from bench.tune.objective import SeedProcessDied

    train = fake_train()
    kill = {1, 2} if requeued else {1}

    def dying(spec, *, run_dir=None, **kw):
        trial = int(re.search(r"trial(\d+)", str(run_dir)).group(1))
        if trial in kill and spec.seed == 1:
            raise SeedProcessDied(1, exitcode)
        return train(spec, run_dir=run_dir, **kw)

    url, logs = str(tmp_path / "s.journal"), []
    run_worker(url, settings(tmp_path, seeds=(0, 1)), load_space("ppo"), 3, "none", 0, train_fn=dying, log=logs.append)
    by = {t.number: t for t in open_study(url, "s", None, None).trials}
    assert by[1].state.name == "FAIL" and by[1].user_attrs["fail_reason"] == f"SeedProcessDied: seed 1's process died (exit code {exitcode})"
    if requeued:
        assert by[2].params == by[1].params and by[2].state.name == "FAIL"  # the retry, killed again
        assert by[2].user_attrs["retried_from"] == 1 and by[2].user_attrs["signal_retries"] == 1
        assert by[2].user_attrs["retry_reason"] == "seed process killed by signal 15"
        assert by[3].params != by[1].params and by[3].state.name == "COMPLETE"  # not re-queued a second time
        assert [m for m in logs if "re-queued" in m] == [m for m in logs if m.startswith("[worker 0] trial 1:")]
    else:
        assert by[2].params != by[1].params and "retried_from" not in by[2].user_attrs
        assert not any("re-queued" in m for m in logs)
    assert len(by) == (5 if requeued else 4) and counts(open_study(url, "s", None, None))["COMPLETE"] == 3


def test_repeated_errors_stop_the_worker_with_one_line(tmp_path):
    train = fake_train(lambda trial, seed: "error")
    with pytest.raises(UserError, match=r"3 trials in a row raised errors \(last: RuntimeError: simulated bug"):
        run_worker(str(tmp_path / "s.journal"), settings(tmp_path), load_space("ppo"), 10, "none", 0,
                   train_fn=train)


def test_pruner_stops_all_seeds_and_records_reason(tmp_path):
    # trials after the 5 start-up ones are worse at every step: the median pruner stops them early
    train = fake_train(lambda trial, seed: None)

    def worse(spec, **kw):
        trial = int(re.search(r"trial(\d+)", str(kw["run_dir"])).group(1))
        if trial >= 5:
            spec = spec.__class__(**{**spec.__dict__, "seed": spec.seed - 100})
        return train(spec, **kw)

    url = str(tmp_path / "s.journal")
    run_worker(url, settings(tmp_path, seeds=(0, 1)), load_space("ppo"), 7, "median", 0, train_fn=worse)
    study = open_study(url, "s", None, None)
    pruned = [t for t in study.trials if t.state.name == "PRUNED"]
    assert [t.number for t in pruned] == [5, 6]
    for t in pruned:
        assert t.user_attrs["prune_reason"].startswith("pruned at step 100")
        assert max(t.intermediate_values) == 100  # both seeds stopped at the first step after warm-up
    assert sum(1 for c in train.calls if c[0] == 5) == 2


def test_a_trial_beyond_the_target_is_surplus_unless_an_earlier_one_failed():
    from optuna.trial import TrialState

    from bench.tune.objective import SurplusTrial, _check_not_surplus

    study = optuna.create_study()
    first, second, third = study.ask(), study.ask(), study.ask()  # three workers start at once, target 2
    _check_not_surplus(second, 2)
    with pytest.raises(SurplusTrial, match="the study's 2 trials were already started by other workers"):
        _check_not_surplus(third, 2)
    assert study.trials[2].user_attrs["surplus"] is True
    study.tell(first, state=TrialState.FAIL)  # a failed trial frees its place
    _check_not_surplus(third, 2)
    _check_not_surplus(study.ask(), None)  # no target: never surplus
