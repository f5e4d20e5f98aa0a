"""bench tune end to end at smoke budgets (in-process), bad input, resume, reports, best file."""

from __future__ import annotations

import pandas as pd
import pytest
import yaml

from bench.cli import main
from bench.tune.study import counts, open_study

from tune_helpers import tune_args

ALGOS = ["vpg", "trpo", "ppo", "a2c", "sac", "td3"]


@pytest.mark.parametrize("algo", ALGOS)
def test_smoke_every_algorithm(tmp_path, algo, capsys):
    assert main(tune_args(tmp_path, algo, 2, 300, eval_freq=100)) == 0
    out = capsys.readouterr().out
    assert "this run: 2 complete, 0 pruned, 0 failed" in out
    study = open_study(str(tmp_path / "s.journal"), f"{algo}-Pendulum-v1", None, None)
    assert counts(study)["COMPLETE"] == 2
    assert study.user_attrs["algo"] == algo and study.user_attrs["env"] == "Pendulum-v1"
    for t in study.trials:
        assert (tmp_path / "results" / "Pendulum-v1" / algo / f"tune-{algo}-Pendulum-v1" / f"trial{t.number}"
                / "seed0" / "eval.csv").is_file()
        assert t.user_attrs["hyperparams"]["net_arch"] == [8]
    best = yaml.safe_load((tmp_path / "reports" / f"{algo}-Pendulum-v1" / "best.yaml").read_text())
    assert best["algo"] == algo and best["value"] == pytest.approx(max(t.value for t in study.trials))
    assert {"learning_rate", "gamma"} <= set(best["hyperparams"])


def test_report_files_tables_and_best_file_trains(tmp_path, capsys):
    assert main(tune_args(tmp_path, "ppo", 3, 400)) == 0
    rep = tmp_path / "reports"
    folder = rep / "ppo-Pendulum-v1"
    for name in ["history.png", "contour_learning_rate_gamma.png", "importances.png", "trials.csv",
                 "importances.csv", "summary.md", "best.yaml"]:
        assert (folder / name).stat().st_size > 0, name
    assert (folder / "history.png").read_bytes()[:4] == b"\x89PNG"
    trials = pd.read_csv(folder / "trials.csv")
    assert len(trials) == 3 and set(trials["state"]) == {"COMPLETE"}
    table = pd.read_csv(rep / "Pendulum-v1" / "table1_hyperparams.csv")
    assert list(table.columns) == ["Hyperparameter", "PPO"]
    assert table["Hyperparameter"].tolist()[:5] == ["Learning rate (η)", "Discount factor (γ)",
                                                   "GAE parameter (λ)", "Entropy coef. (β)", "Polyak update (τ)"]
    md = (rep / "Pendulum-v1" / "table1_hyperparams.md").read_text()
    assert "| Learning rate (η) |" in md
    tex = (rep / "Pendulum-v1" / "table1_hyperparams.tex").read_text()
    assert r"\begin{tabular}{lr}" in tex and r"$\gamma$" in tex
    best = yaml.safe_load((folder / "best.yaml").read_text())
    # the best file is a `bench train --hyperparams FILE` input as is
    capsys.readouterr()
    assert main(["train", "--algo", "ppo", "--env", "Pendulum-v1", "--timesteps", "200", "--hyperparams",
                 str(folder / "best.yaml"), "--out", str(tmp_path / "train"), "--eval-freq", "0",
                 "--no-progress"]) == 0
    import json

    manifest = json.loads((tmp_path / "train" / "Pendulum-v1" / "ppo" / "seed0" / "manifest.json").read_text())
    for key in ("learning_rate", "gamma", "gae_lambda", "ent_coef", "net_arch"):
        assert manifest["hyperparams"][key] == pytest.approx(best["hyperparams"][key]), key


def test_rerun_continues_to_the_total_target(tmp_path, capsys):
    assert main(tune_args(tmp_path, "a2c", 2, 200, eval_freq=100)) == 0
    assert main(tune_args(tmp_path, "a2c", 3, 200, eval_freq=100)) == 0
    out = capsys.readouterr().out
    assert "2 complete, 0 pruned, 0 failed, 0 running; target 3" in out
    assert "this run: 1 complete" in out
    assert main(tune_args(tmp_path, "a2c", 3, 200, eval_freq=100)) == 0  # done: nothing to do
    assert "this run: 0 complete, 0 pruned, 0 failed" in capsys.readouterr().out
    study = open_study(str(tmp_path / "s.journal"), "a2c-Pendulum-v1", None, None)
    assert [t.number for t in study.trials] == [0, 1, 2]
    # the resumed sampler does not replay the first trials' random start-up points
    assert len({t.params["learning_rate"] for t in study.trials}) == 3


def test_report_only_and_final_test(tmp_path, capsys):
    assert main(tune_args(tmp_path, "a2c", 2, 200, "--final-test", "--test-episodes", "3", eval_freq=100)) == 0
    out = capsys.readouterr().out
    assert "final test (3 episodes): mean" in out
    tests = pd.read_csv(tmp_path / "reports" / "a2c-Pendulum-v1" / "test_rewards.csv")
    assert len(tests) == 3 and tests["return"].between(-2000, 0).all()
    t2 = (tmp_path / "reports" / "Pendulum-v1" / "table2_test_rewards.md").read_text()
    assert "| Test-3 |" in t2 and "Mean (1-3)" in t2
    (tmp_path / "reports" / "Pendulum-v1" / "table1_hyperparams.csv").unlink()
    assert main(["tune", "--report-only", "--env", "Pendulum-v1", "--storage", str(tmp_path / "s.journal"),
                 "--report-dir", str(tmp_path / "reports")]) == 0
    assert (tmp_path / "reports" / "Pendulum-v1" / "table1_hyperparams.csv").is_file()


# ------------------------------------------------------------------------ bad input
def _err(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err, "no error message"
    return err[-1]


@pytest.mark.parametrize("flag, value, message", [
    ("--trials", "0", "error: --trials must be >= 1, got 0"),
    ("--trials", "-3", "error: --trials must be >= 1, got -3"),
    ("--timesteps", "0", "error: --timesteps must be >= 1, got 0"),
    ("--workers", "0", "error: --workers must be >= 1, got 0"),
    ("--seeds-per-trial", "0", "error: --seeds-per-trial must be >= 1, got 0"),
])
def test_bad_numbers(tmp_path, capsys, flag, value, message):
    args = tune_args(tmp_path, "ppo", 2, 200)
    args[args.index(flag) + 1] if flag in args else args.extend([flag, value])
    if flag in ("--trials", "--timesteps"):
        args[args.index(flag) + 1] = value
    assert main(args) == 2
    assert _err(capsys) == message
    assert not (tmp_path / "results").exists()


def test_unreachable_storage(tmp_path, capsys):
    url = "postgresql://nobody@127.0.0.1:1/nothing"
    assert main(tune_args(tmp_path, "ppo", 2, 200, storage=url)) == 2
    msg = _err(capsys)
    assert msg.startswith("error: cannot open storage postgresql://nobody@127.0.0.1:1/nothing:")
    assert msg.endswith("check that the server is running and the URL is right")


def test_unknown_storage_scheme_and_unknown_key(tmp_path, capsys):
    assert main(tune_args(tmp_path, "ppo", 2, 200, storage="redis://localhost/0")) == 2
    assert "has an unsupported scheme" in _err(capsys)
    assert main(tune_args(tmp_path, "ppo", 2, 200, "--set", "learning_rat=1e-3")) == 2
    assert "unknown hyperparameter 'learning_rat' for ppo (--set): did you mean 'learning_rate'?" in _err(capsys)


def test_study_for_another_algo_or_env(tmp_path, capsys):
    assert main(tune_args(tmp_path, "a2c", 1, 200, "--study-name", "mine", eval_freq=100)) == 0
    capsys.readouterr()
    assert main(tune_args(tmp_path, "ppo", 1, 200, "--study-name", "mine")) == 2
    assert _err(capsys) == ("error: study 'mine' exists for algo 'a2c', not 'ppo'; use --algo a2c to continue it, "
                            "or another --study-name")
    args = tune_args(tmp_path, "a2c", 1, 200, "--study-name", "mine", eval_freq=100)
    args[args.index("Pendulum-v1")] = "MountainCarContinuous-v0"
    assert main(args) == 2
    assert "exists for env 'Pendulum-v1', not 'MountainCarContinuous-v0'; use --env Pendulum-v1" in _err(capsys)
    args = tune_args(tmp_path, "a2c", 1, 300, "--study-name", "mine", eval_freq=100)
    assert main(args) == 2
    assert "exists for timesteps 200, not 300" in _err(capsys)


def test_study_not_made_by_bench_tune(tmp_path, capsys):
    from bench.tune.storage import open_storage

    study = optuna_study = __import__("optuna").create_study(study_name="plain",
                                                             storage=open_storage(str(tmp_path / "s.journal")))
    optuna_study.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=1)
    assert main(tune_args(tmp_path, "ppo", 2, 200, "--study-name", "plain")) == 2
    assert _err(capsys) == (f"error: study 'plain' in {tmp_path / 's.journal'} was not made by bench tune "
                            f"(no algo/env attributes); choose another --study-name")
    assert len(study.trials) == 1
