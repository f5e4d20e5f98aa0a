"""Loading run folders: every row of eval.csv arrives; every broken run is listed, none fails the load."""

import json

import numpy as np
import pandas as pd
import pytest

from bench.errors import UserError
from bench.report import data as D
from bench.report.synthetic import write_run

from .conftest import ALGOS, ENVS, SEEDS
from .helpers import break_runs


def test_curves_are_the_union_of_eval_csv(suite):
    rs = D.load_runs(suite)
    assert len(rs.runs) == len(ENVS) * len(ALGOS) * len(SEEDS)
    assert rs.problems.empty
    raw = pd.read_csv(suite / "Walker2d-v5" / "SAC" / "seed3" / "eval.csv")
    got = rs.curves.query("env == 'Walker2d-v5' and algo == 'SAC' and seed == 3")
    np.testing.assert_array_equal(got["return"].to_numpy(), raw["return"].to_numpy())
    np.testing.assert_array_equal(got["timesteps"].to_numpy(), raw["timesteps"].to_numpy())
    assert list(rs.curves.columns) == ["env", "algo", "seed", "timesteps", "episode", "return", "length", "is_success"]
    assert len(rs.curves) == len(rs.runs) * 8 * 3


def test_broken_runs_are_listed_not_fatal(suite):
    expected = break_runs(suite)
    rs = D.load_runs(suite)
    problems = dict(zip(rs.problems["run_dir"], rs.problems["problem"]))
    for run_dir, text in expected.items():
        assert run_dir in problems, run_dir
        assert text in problems[run_dir], (run_dir, problems[run_dir])
    assert len(rs.runs) == len(ENVS) * len(ALGOS) * len(SEEDS) - len(expected)
    used = set(zip(rs.runs["env"], rs.runs["algo"], rs.runs["seed"]))
    assert ("Hopper-v5", "PPO", 1) not in used and ("Hopper-v5", "PPO", 2) in used
    # the broken ones are not "missing": they exist, and are listed once
    assert not rs.problems["problem"].str.startswith("missing").any()
    kinds = dict(zip(rs.problems["run_dir"], rs.problems["kind"]))
    assert kinds.pop("Walker2d-v5/A2C/seed3") == "incomplete"
    assert set(kinds.values()) == {"broken"}


def test_running_run_can_be_included(suite):
    write_run(suite, "Hopper-v5", "PPO", 9, [1000, 2000], np.full((2, 3), 7.0), status="running", timesteps=8000)
    assert ("Hopper-v5", "PPO", 9) not in set(zip(*[D.load_runs(suite).runs[c] for c in ("env", "algo", "seed")]))
    rs = D.load_runs(suite, include_incomplete=True)
    row = rs.runs.query("seed == 9")
    assert len(row) == 1 and row["status"].item() == "running" and row["last_timesteps"].item() == 2000
    assert rs.problems["problem"].str.contains("included").any()


def test_failed_status_and_bad_manifest_keys(suite):
    d = suite / "Hopper-v5" / "A2C" / "seed0"
    m = json.loads((d / "manifest.json").read_text())
    (d / "manifest.json").write_text(json.dumps({**m, "status": "failed"}))
    d2 = suite / "Hopper-v5" / "A2C" / "seed4"
    m2 = json.loads((d2 / "manifest.json").read_text())
    del m2["algo"]
    (d2 / "manifest.json").write_text(json.dumps(m2))
    problems = dict(zip(*[D.load_runs(suite).problems[c] for c in ("run_dir", "problem")]))
    assert "status 'failed'" in problems["Hopper-v5/A2C/seed0"]
    assert problems["Hopper-v5/A2C/seed4"] == "manifest.json lacks algo"


def test_missing_runs_are_listed(suite):
    import shutil

    shutil.rmtree(suite / "Hopper-v5" / "SAC" / "seed4")
    shutil.rmtree(suite / "BipedalWalker-v3" / "A2C")
    rs = D.load_runs(suite)
    problems = dict(zip(rs.problems["run_dir"], rs.problems["problem"]))
    assert problems["Hopper-v5/SAC/seed4"] == "missing: no run folder for this seed"
    assert problems["BipedalWalker-v3/A2C"].startswith("missing: no run of this algorithm")


def test_non_finite_rows_dropped_with_a_note(tmp_path):
    write_run(tmp_path, "Hopper-v5", "PPO", 0, [1, 2], np.array([[1.0, np.nan], [2.0, 3.0]]))
    rs = D.load_runs(tmp_path)
    assert len(rs.curves) == 3
    assert rs.problems["problem"].str.contains("dropped 1 row").all()


def test_missing_runs_folder_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        D.load_runs(tmp_path / "nope")


def test_episodes_table_and_task_parameters(episodes_csv, tmp_path):
    path, df = episodes_csv
    eps = D.load_episodes(path)
    assert len(eps) == len(df)
    assert D.task_parameters(eps) == ["height"]
    # string booleans are read as 0/1; any extra numeric column is a task parameter
    df2 = df.assign(is_success=df["is_success"].map({True: "True", False: "False"}), x=1.5)
    df2.to_csv(tmp_path / "e2.csv", index=False)
    eps2 = D.load_episodes(tmp_path / "e2.csv")
    assert eps2["is_success"].sum() == df["is_success"].sum()
    assert D.task_parameters(eps2) == ["height", "x"]
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(UserError, match="lacks column"):
        D.load_episodes(tmp_path / "bad.csv")


def test_default_episodes_path(tmp_path, suite, episodes_csv):
    path, _ = episodes_csv  # tmp_path/reports/episodes.csv, beside tmp_path/results
    assert D.default_episodes_path(suite) == path
    (suite / "episodes.csv").write_text(path.read_text())
    assert D.default_episodes_path(suite) == suite / "episodes.csv"
    (tmp_path / "x" / "other").mkdir(parents=True)
    assert D.default_episodes_path(tmp_path / "x" / "other") is None


def test_tuning_trials_are_not_the_suites_runs(suite):
    # bench tune writes <env>/<algo>/tune-<study>/trial<n>/seed<k>/: same (env, algo, seed) as the suite's runs
    trial = suite / "Hopper-v5" / "PPO" / "tune-s1" / "trial0"
    import shutil

    shutil.copytree(suite / "Hopper-v5" / "PPO" / "seed0", trial / "seed0")
    rs = D.load_runs(suite)
    assert rs.skipped_tuning == 1 and rs.problems.empty
    inside = D.load_runs(trial)  # pointed at the study folder, the trials are the runs
    assert len(inside.runs) == 1 and inside.skipped_tuning == 0


def test_runs_may_point_at_one_run_folder(suite):
    rs = D.load_runs(suite / "Hopper-v5" / "SAC" / "seed3")
    assert list(rs.runs["run_dir"]) == ["seed3"] and rs.problems.empty


def test_default_episodes_lookup_finds_a_grids_tables(tmp_path):
    """`bench grid` writes its episodes table to <out>/tables/episodes.csv: `bench report --runs <out>`
    must use it instead of falling back to the last periodic evaluation."""
    runs = tmp_path / "grid"
    (runs / "tables").mkdir(parents=True)
    assert D.default_episodes_path(runs) is None
    (runs / "tables" / "episodes.csv").write_text("env,algo,seed,run_dir,episode,return,length\n")
    assert D.default_episodes_path(runs) == runs / "tables" / "episodes.csv"
    (runs / "episodes.csv").write_text("env,algo,seed,run_dir,episode,return,length\n")
    assert D.default_episodes_path(runs) == runs / "episodes.csv"  # an episodes table at the root wins
