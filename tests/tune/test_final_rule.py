"""`bench tune --final-test`'s runs follow the run folder's rule (bench.runfolder.RunFolder.decide,
issue 29) with restart="any": a final folder is reused or resumed only when the rule continues it,
anything else is retrained from step 0 (studies/README.md).  Folders are written by hand."""

from __future__ import annotations

import json

import optuna
import pytest
import yaml

from bench.config import resolve_hyperparams
from bench.tune.final import final_jobs, final_key

HP = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "gamma": 0.95}


@pytest.fixture
def study(tmp_path):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    s = optuna.create_study(study_name="ppo-Pendulum-v1", direction="maximize")
    for key, value in {"env": "Pendulum-v1", "algo": "ppo", "preset": "tuned", "timesteps": 128,
                       "eval_freq": 64, "eval_episodes": 1}.items():
        s.set_user_attr(key, value)
    s.add_trial(optuna.trial.create_trial(params={}, distributions={}, value=1.0))
    return s


def _best(tmp_path):
    path = tmp_path / "best.yaml"
    path.write_text(yaml.safe_dump({"study": "ppo-Pendulum-v1", "algo": "ppo", "env": "Pendulum-v1",
                                    "hyperparams": HP}))
    return path


def _final(tmp_path, study, best, steps=128, checkpoint=False, status="complete", **hp_changes):
    rd = tmp_path / "out" / "Pendulum-v1" / "ppo" / "tune-ppo-Pendulum-v1" / "final" / "seed1"
    rd.mkdir(parents=True)
    hp = {**resolve_hyperparams("ppo", "Pendulum-v1", "tuned", best, None), **hp_changes}
    m = {"env": "Pendulum-v1", "algo": "ppo", "seed": 1, "status": status, "steps_done": steps,
         "hyperparams": json.loads(json.dumps(hp, default=str)),
         "tune": {"study": "ppo-Pendulum-v1", "final": True, "final_key": final_key(study, best, 128)}}
    (rd / "manifest.json").write_text(json.dumps(m))
    if checkpoint:
        (rd / "checkpoints").mkdir()
        (rd / "checkpoints" / "model.zip").write_text("x")
    return rd


def _flags(tmp_path, study, best):
    [job] = final_jobs(study, best, tmp_path / "out", 128, [1], 2)
    return job.args[0].resume, job.args[0].force


def test_a_final_run_the_rule_continues_is_reused_or_resumed(tmp_path, study):
    best = _best(tmp_path)
    _final(tmp_path, study, best)
    assert _flags(tmp_path, study, best) == (True, False)  # complete at the budget: reused


def test_an_interrupted_final_run_resumes_from_its_checkpoint(tmp_path, study):
    best = _best(tmp_path)
    _final(tmp_path, study, best, steps=64, checkpoint=True, status="interrupted")
    assert _flags(tmp_path, study, best) == (True, False)


def test_a_final_run_with_other_hyperparameters_is_retrained_not_a_failed_seed(tmp_path, study):
    """Same final key (study, best trial, best file, budget), but the preset resolved otherwise when
    it was trained: before, it was resumed and train refused it ("use --force", a flag bench tune
    lacks), so the seed failed on every rerun; the rule retrains it from step 0."""
    best = _best(tmp_path)
    _final(tmp_path, study, best, vf_coef=0.25)
    assert _flags(tmp_path, study, best) == (False, True)


def test_an_unfinished_final_run_without_checkpoint_and_another_key_retrain(tmp_path, study):
    best = _best(tmp_path)
    rd = _final(tmp_path, study, best, steps=64, status="failed")
    assert _flags(tmp_path, study, best) == (False, True)
    m = json.loads((rd / "manifest.json").read_text())
    m.update(status="complete", steps_done=128)
    m["tune"]["final_key"]["best_trial"] = 7  # trained for another best trial
    (rd / "manifest.json").write_text(json.dumps(m))
    assert _flags(tmp_path, study, best) == (False, True)
