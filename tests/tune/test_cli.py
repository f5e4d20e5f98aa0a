"""bench tune end to end at smoke budgets (in-process), bad input, resume, reports, best file."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
import yaml

from bench.cli import main
from bench.tune.study import counts, open_study

from tune_helpers import REPO, tune_args

ALGOS = ["vpg", "trpo", "ppo", "a2c", "sac", "td3", "tqc", "crossq", "ppo-lstm"]


@pytest.mark.slow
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
    assert sorted(p.name for p in rep.iterdir()) == ["ppo-Pendulum-v1"]  # a study writes only its own folder
    tables = tmp_path / "tables"
    assert main(["tune", "--tables", "--env", "Pendulum-v1", "--storage", str(tmp_path / "s.journal"),
                 "--out", str(tables)]) == 0
    assert "tables of Pendulum-v1 from 1 study (ppo-Pendulum-v1)" in capsys.readouterr().out
    table = pd.read_csv(tables / "table1_hyperparams.csv")
    assert list(table.columns) == ["Hyperparameter", "PPO"]
    assert table["Hyperparameter"].tolist()[:5] == ["Learning rate (η)", "Discount factor (γ)",
                                                   "GAE parameter (λ)", "Entropy coef. (β)", "Polyak update (τ)"]
    md = (tables / "table1_hyperparams.md").read_text()
    assert "| Learning rate (η) |" in md
    assert "Sources: ppo: study 'ppo-Pendulum-v1' (3 complete, 0 pruned)" in md
    sources = pd.read_csv(tables / "sources.csv")
    assert sources[["algo", "study", "used", "complete"]].values.tolist() == [["ppo", "ppo-Pendulum-v1", True, 3]]
    tex = (tables / "table1_hyperparams.tex").read_text()
    assert r"\begin{tabular}{lr}" in tex and r"$\gamma$" in tex
    best = yaml.safe_load((folder / "best.yaml").read_text())
    # the best file is a `bench train --hyperparams FILE` input as is
    capsys.readouterr()
    assert main(["train", "--algo", "ppo", "--env", "Pendulum-v1", "--timesteps", "200", "--hyperparams",
                 str(folder / "best.yaml"), "--out", str(tmp_path / "train"), "--eval-freq", "0",
                 "--quiet"]) == 0
    import json

    manifest = json.loads((tmp_path / "train" / "Pendulum-v1" / "ppo" / "seed0" / "manifest.json").read_text())
    for key in ("learning_rate", "gamma", "gae_lambda", "ent_coef", "net_arch"):
        assert manifest["hyperparams"][key] == pytest.approx(best["hyperparams"][key]), key


def test_best_file_names_itself_as_a_reader_of_the_repository_types_it(tmp_path):
    from bench.tune.report import command_path

    clone, worktree = tmp_path / "clone", tmp_path / "wt"
    (clone / ".git").mkdir(parents=True)
    worktree.mkdir()
    (worktree / ".git").write_text("gitdir: /elsewhere/.git/worktrees/wt\n")  # a git worktree's .git is a file
    assert command_path(clone / "reports" / "seed001" / "tune" / "best.yaml") == "reports/seed001/tune/best.yaml"
    assert command_path(worktree / "reports" / "x" / ".." / "best.yaml") == "reports/best.yaml"
    outside = tmp_path / "loose" / "best.yaml"
    assert command_path(outside) == str(outside)  # no work tree above it: the path as given


@pytest.mark.slow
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


@pytest.mark.slow
def test_final_test_reuses_complete_seeds_resumes_interrupted_ones_and_retrains_on_a_new_budget(tmp_path, capsys):
    import json

    from bench.train import train
    from bench.tune.final import final_jobs

    args = tune_args(tmp_path, "a2c", 2, 200, "--final-test", "--final-seeds", "2", "--test-episodes", "2",
                     eval_freq=100)
    assert main(args) == 0
    final = tmp_path / "results" / "Pendulum-v1" / "a2c" / "tune-a2c-Pendulum-v1" / "final"
    report = tmp_path / "reports" / "a2c-Pendulum-v1"

    def manifest(seed):
        return json.loads((final / f"seed{seed}" / "manifest.json").read_text())

    first = {s: manifest(s) for s in (1, 2)}
    tests = pd.read_csv(report / "test_rewards.csv")
    assert first[1]["tune"]["final_key"]["timesteps"] == 200 and first[1]["tune"]["final_key"]["best_trial"] in (0, 1)
    capsys.readouterr()

    # the same command again: both seeds are reused as they are, test episodes included
    assert main(args) == 0
    out = capsys.readouterr().out
    assert out.count("already complete at 200 steps") == 2
    assert {s: manifest(s)["sessions"] for s in (1, 2)} == {s: first[s]["sessions"] for s in (1, 2)}
    pd.testing.assert_frame_equal(pd.read_csv(report / "test_rewards.csv"), tests)

    # seed 2 killed after its checkpoint at the first evaluation: the rerun resumes it from there
    study = open_study(str(tmp_path / "s.journal"), "a2c-Pendulum-v1", None, None)
    [job] = final_jobs(study, report / "best.yaml", tmp_path / "results", 200, [2], 2)
    spec, run_dir, extra, _ = job.args
    assert spec.resume and not spec.force  # complete and trained for this key

    def boom(step, returns):
        if step >= 200:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(replace(spec, resume=False, force=True), run_dir=Path(run_dir), on_eval=boom, extra_manifest=extra)
    killed = manifest(2)
    assert killed["status"] == "interrupted" and 0 < killed["checkpoint_steps"] < 200
    assert main(args) == 0
    resumed = manifest(2)
    assert resumed["status"] == "complete" and resumed["steps_done"] == 200
    assert [(x["status"], x["from_steps"]) for x in resumed["sessions"]] == [
        ("interrupted", 0), ("complete", killed["checkpoint_steps"])]
    assert manifest(1)["sessions"] == first[1]["sessions"]  # seed 1 untouched
    assert pd.read_csv(report / "test_rewards.csv").groupby("seed").size().to_dict() == {1: 2, 2: 2}

    # another budget is another final test: both seeds retrained from step 0, two at a time
    capsys.readouterr()
    assert main([*args, "--final-timesteps", "240", "--workers", "2"]) == 0
    for s in (1, 2):
        m = manifest(s)
        assert m["steps_done"] == 240 and len(m["sessions"]) == 1 and m["tune"]["final_key"]["timesteps"] == 240
    assert "final test seed 1: ok" in capsys.readouterr().out
    assert study.user_attrs["final_test"]["timesteps"] == 240


def test_report_only_and_final_test_on_fresh_seeds(tmp_path, capsys):
    assert main(tune_args(tmp_path, "a2c", 2, 200, "--final-test", "--final-seeds", "2", "--test-episodes", "3",
                          eval_freq=100)) == 0
    out = capsys.readouterr().out
    folder = tmp_path / "reports" / "a2c-Pendulum-v1"
    tests = pd.read_csv(folder / "test_rewards.csv")
    # two fresh seeds (the tuning seed is 0), three test episodes each
    assert tests.groupby("seed").size().to_dict() == {1: 3, 2: 3}
    assert tests["return"].between(-2000, 0).all()
    means = tests.groupby("seed")["return"].mean()
    study = open_study(str(tmp_path / "s.journal"), "a2c-Pendulum-v1", None, None)
    final = study.user_attrs["final_test"]
    assert final["seeds"] == [1, 2] and final["seed_means"] == pytest.approx(means.tolist())
    assert final["std"] == pytest.approx(means.std(ddof=1))
    best = max(t.value for t in study.trials)
    line = next(l for l in out.splitlines() if l.startswith("final test:"))
    assert f"best trial's tuning objective {best:.4g} vs retrained test mean {means.mean():.4g} ± " in line
    summary = (folder / "summary.md").read_text()
    assert "optimistically biased" in summary and f"retrained test mean {means.mean():.4g}" in summary
    # Table 2 comes from the storage alone (the report folder is not needed)
    for f in folder.iterdir():
        f.unlink()
    assert main(["tune", "--tables", "--env", "Pendulum-v1", "--storage", str(tmp_path / "s.journal"),
                 "--out", str(tmp_path / "tables")]) == 0
    t2 = pd.read_csv(tmp_path / "tables" / "table2_test_rewards.csv").set_index("Test")["A2C"]
    assert t2.iloc[:2].tolist() == pytest.approx(means.tolist(), rel=1e-5)
    assert t2.index[:2].tolist() == ["Seed 1 (mean of its 3 test episodes)", "Seed 2 (mean of its 3 test episodes)"]
    assert t2["Mean over seeds"] == pytest.approx(means.mean(), rel=1e-5)
    assert t2["Std over seeds (ddof=1)"] == pytest.approx(means.std(ddof=1), rel=1e-5)
    assert t2["Best tuning objective (best of N: optimistic)"] == pytest.approx(best)
    assert main(["tune", "--report-only", "--env", "Pendulum-v1", "--storage", str(tmp_path / "s.journal"),
                 "--report-dir", str(tmp_path / "reports")]) == 0
    assert (folder / "summary.md").is_file() and not (tmp_path / "reports" / "Pendulum-v1").exists()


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


def test_unknown_preset_or_space_lists_the_names_now(tmp_path, capsys):
    assert main(tune_args(tmp_path, "ppo", 2, 200, "--preset", "paper-tp")) == 2
    assert _err(capsys) == ("error: unknown preset 'paper-tp': did you mean 'paper-tpe'? choose one of paper-pg, "
                            "paper-tpe, sb3, tuned")
    assert main(tune_args(tmp_path, "ppo", 2, 200, "--space", "seed01_ppo")) == 2
    msg = _err(capsys)
    assert "search-space file 'seed01_ppo' does not exist" in msg and "paper-tpe_ppo" in msg and "seed001" not in msg
    assert not (tmp_path / "results").exists()


@pytest.mark.slow
@pytest.mark.parametrize("space, preset", [("paper-tpe_sac", "paper-tpe"), ("seed001_sac", "seed001")])
def test_the_committed_tune_command_continues_its_study_by_either_name(tmp_path, capsys, space, preset):
    """scripts/seed001/tune.sh's command for SAC on a copy of results/seed001-tune/studies.journal, with
    the space and preset by their names now or their old ones: the same study (no trial to run), and
    its best file as committed in reports/seed001/tune/ (its recorded preset: seed001)."""
    import shutil

    shutil.copy(REPO / "results" / "seed001-tune" / "studies.journal", tmp_path / "s.journal")
    assert main(["tune", "--algo", "sac", "--env", "BipedalWalker-v3", "--space", space, "--preset", preset,
                 "--seeds-per-trial", "2", "--trials", "20", "--workers", "2", "--timesteps", "30000",
                 "--eval-freq", "6000", "--storage", str(tmp_path / "s.journal"), "--out", str(tmp_path / "out"),
                 "--report-dir", str(tmp_path / "rep")]) == 0
    assert "this run: 0 complete, 0 pruned, 0 failed" in capsys.readouterr().out
    best = yaml.safe_load((tmp_path / "rep" / "sac-BipedalWalker-v3" / "best.yaml").read_text())
    committed = yaml.safe_load((REPO / "reports" / "seed001" / "tune" / "sac-BipedalWalker-v3" / "best.yaml").read_text())
    assert best["preset"] == "seed001" and (best["trial"], best["hyperparams"]) == (committed["trial"],
                                                                                   committed["hyperparams"])
    assert not list((tmp_path / "out").rglob("manifest.json"))  # nothing trained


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
    journal = tmp_path / "s.journal"
    assert _err(capsys) == (f"error: study 'mine' in journal file {journal} exists for algo 'a2c', not 'ppo'; "
                            f"use --algo a2c to continue it, or another --study-name")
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
    assert _err(capsys) == (f"error: study 'plain' in journal file {tmp_path / 's.journal'} was not made by bench tune "
                            f"(no algo/env attributes); choose another --study-name")
    assert len(study.trials) == 1


def test_tables_use_every_study_of_the_env_and_name_them(tmp_path, capsys):
    for name, trials in (("small", 1), ("big", 2)):
        assert main(tune_args(tmp_path, "a2c", trials, 200, "--study-name", name, "--quiet", eval_freq=100)) == 0
    out = capsys.readouterr().out
    assert "trial 0:" not in out  # --quiet: no line per trial
    assert main(["tune", "--tables", "--env", "Pendulum-v1", "--storage", str(tmp_path / "s.journal"),
                 "--out", str(tmp_path / "t")]) == 0
    assert "tables of Pendulum-v1 from 2 studies (small, big)" in capsys.readouterr().out
    src = pd.read_csv(tmp_path / "t" / "sources.csv")
    assert src[["study", "used", "complete"]].values.tolist() == [["big", True, 2], ["small", False, 1]]
    md = (tmp_path / "t" / "table1_hyperparams.md").read_text()
    assert "a2c: study 'big' (2 complete, 0 pruned)" in md and "(not used: small, fewer trials)" in md
    assert not (tmp_path / "t" / "table2_test_rewards.csv").exists()  # no final test anywhere


def test_one_line_per_finished_trial_and_equal_steps(tmp_path, capsys):
    # rollouts of 48 or 64 steps do not divide 200: rounded to whole rollouts, trials would train 240 or 256
    args = tune_args(tmp_path, "a2c", 2, 200, eval_freq=100)
    i = args.index("n_steps=8")
    del args[i - 1:i + 1]
    assert main(args + ["--space", str(_space_with_n_steps(tmp_path))]) == 0
    out = capsys.readouterr().out
    lines = [l for l in out.splitlines() if "] trial " in l]
    assert len(lines) == 2
    for i, line in enumerate(lines):
        assert re.fullmatch(rf"\[worker 0\] trial {i}: value -?[0-9.e+]+, 200 steps, [0-9.]+ s", line), line
    study = open_study(str(tmp_path / "s.journal"), "a2c-Pendulum-v1", None, None)
    assert [t.user_attrs["steps"] for t in study.trials] == [200, 200]
    assert {t.params["n_steps"] for t in study.trials} <= {48, 64}
    for t in study.trials:
        manifest = yaml.safe_load((tmp_path / "results" / "Pendulum-v1" / "a2c" / "tune-a2c-Pendulum-v1"
                                   / f"trial{t.number}" / "seed0" / "manifest.json").read_text())
        assert manifest["steps_done"] == 200
        assert max(t.intermediate_values) == 200


def _space_with_n_steps(tmp_path):
    f = tmp_path / "space.yaml"
    f.write_text("space:\n  n_steps: {type: categorical, choices: [48, 64]}\n")
    return f


def test_eval_freq_must_divide_the_budget(tmp_path, capsys):
    assert main(tune_args(tmp_path, "a2c", 1, 250, eval_freq=100)) == 2
    assert _err(capsys) == ("error: --eval-freq 100 does not divide --timesteps 250, so trials would not all stop "
                            "at the budget; pass an --eval-freq dividing it (e.g. 25)")
    from bench.commands.tune import default_eval_freq

    assert [default_eval_freq(t) for t in (15000, 250, 1000)] == [1500, 25, 100]


def test_cto_rl_tunes_its_wrapper_hyperparameters(tmp_path, capsys):
    space = tmp_path / "cto.yaml"
    space.write_text("replace: true\nspace:\n  w_imi: {type: float, low: 0.3, high: 0.7}\n"
                     "  learning_rate: {type: float, low: 1.0e-4, high: 1.0e-3, log: true}\n")
    args = ["tune", "--algo", "cto-rl", "--env", "LaikagoJumpUp-v0", "--trials", "1", "--timesteps", "128",
            "--eval-freq", "64", "--eval-episodes", "1", "--storage", str(tmp_path / "s.journal"),
            "--out", str(tmp_path / "r"), "--report-dir", str(tmp_path / "rep"), "--space", str(space)]
    for s in ("n_steps=64", "batch_size=64", "n_epochs=1", "n_envs=1", "net_arch=[8]"):
        args += ["--set", s]
    assert main(args + ["--set", "w_imi=heavy"]) == 2  # validated like any other key, before any trial
    assert "w_imi" in _err(capsys) and not (tmp_path / "r").exists()
    assert main(args) == 0
    study = open_study(str(tmp_path / "s.journal"), "cto-rl-LaikagoJumpUp-v0", None, None)
    (t,) = study.trials
    assert t.state.name == "COMPLETE" and 0.3 <= t.user_attrs["hyperparams"]["w_imi"] <= 0.7
    best = yaml.safe_load((tmp_path / "rep" / "cto-rl-LaikagoJumpUp-v0" / "best.yaml").read_text())
    assert best["hyperparams"]["w_imi"] == pytest.approx(t.params["w_imi"])
