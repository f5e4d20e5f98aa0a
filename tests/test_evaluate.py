"""bench evaluate: fixed test seeds, sweeps over a task parameter, success tables."""

import pandas as pd
import pytest

from bench import registry
from bench.config import RunSpec
from bench.errors import CommandFailed, UserError
from pathlib import Path

from bench.evaluate import TEST_SEED_BASE, evaluate_runs, load_run, parse_sweep, run_episodes
from bench.registry import EnvEntry
from bench.train import train


@pytest.fixture(scope="module")
def toy_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("toy")
    for algo, seed in (("ppo", 0), ("ppo", 1), ("a2c", 0)):
        train(RunSpec(env="ToyTarget-v0", algo=algo, seed=seed, timesteps=256, out=root / "results",
                      overrides={"n_steps": 64, "net_arch": [8]} if algo == "ppo" else {"net_arch": [8]},
                      eval_freq=0, progress=False))
    return root


def test_same_test_seeds_give_identical_episodes(toy_runs):
    run = load_run(toy_runs / "results/ToyTarget-v0/ppo/seed0")
    a = run_episodes(run, 3)
    b = run_episodes(run, 3)
    assert a == b and [r["episode"] for r in a] == [0, 1, 2]
    c = run_episodes(run, 3, seed_base=TEST_SEED_BASE + 1)
    assert c[0]["return"] == a[1]["return"]  # episode i uses seed TEST_SEED_BASE + i


@pytest.fixture
def toy_entry(monkeypatch):
    """ToyTarget-v0 as a suite entry with a task parameter 'offset' in [-0.5, 0.5]."""
    entry = EnvEntry("ToyTarget-v0", "gymnasium", task_params={"offset": (-0.5, 0.5)})
    monkeypatch.setitem(registry.ENVS, "ToyTarget-v0", entry)
    return entry


def test_sweep_success_by_parameter(toy_runs, toy_entry):
    out = evaluate_runs(toy_runs / "results", episodes=4, out=toy_runs / "rep", sweep="offset=0:0.15:0.05",
                        progress=False)
    df = out.episodes
    assert sorted(df["offset"].unique()) == pytest.approx([0.0, 0.05, 0.1, 0.15])
    assert len(df) == 3 * 4 * 4  # runs x values x episodes
    md = (toy_runs / "rep" / "success_by_offset.md").read_text()
    shown = [line.split("|")[3].strip() for line in md.splitlines()[4:]]  # rows after caption and header
    n_algos = df["algo"].nunique()
    for v in ("0", "0.05", "0.1", "0.15"):  # 0.05 steps are not rounded together
        assert shown.count(v) == n_algos, (v, md)
    table = pd.read_csv(toy_runs / "rep" / "success_by_offset.csv")
    for _, row in table.iterrows():
        sub = df[(df["algo"] == row["algo"]) & (df["offset"] == row["offset"])]
        assert row["episodes"] == len(sub)
        assert row["successes"] == int(sub["is_success"].sum())
        assert row["success_rate"] == pytest.approx(sub["is_success"].mean())
    agg = pd.read_csv(toy_runs / "rep" / "aggregate.csv").set_index("algo")
    assert agg.loc["ppo", "n_seeds"] == 2 and agg.loc["a2c", "n_seeds"] == 1
    assert agg.loc["ppo", "n_episodes"] == 2 * 4 * 4  # seeds x values x episodes


def test_parse_sweep():
    assert parse_sweep("height=0:0.4:0.05") == ("height", [round(0.05 * k, 10) for k in range(9)])
    assert parse_sweep("x=1,2.5") == ("x", [1.0, 2.5])
    with pytest.raises(UserError, match="sweep must look like height=0:0.4:0.05"):
        parse_sweep("height=0:0.4")


def test_sweeping_a_parameter_no_env_has_is_an_error_before_anything(tmp_path, pendulum_runs):
    with pytest.raises(UserError, match="Pendulum-v1 has no task parameter 'height'"):
        evaluate_runs(pendulum_runs, episodes=1, out=tmp_path / "rep", sweep="height=0.1,0.2", progress=False)
    assert not (tmp_path / "rep").exists()


def test_missing_runs_folder_is_an_error(tmp_path):
    with pytest.raises(UserError, match="runs folder .* does not exist"):
        evaluate_runs(tmp_path / "nope", episodes=2, out=tmp_path / "rep")
    with pytest.raises(UserError, match="episodes must be positive"):
        evaluate_runs(tmp_path, episodes=0, out=tmp_path / "rep")


# ------------------------------------------------------------------ issue 10 mends
import json
import shutil
import subprocess
import sys

import numpy as np

from bench import evaluate as E
from bench import tables as T


@pytest.fixture(scope="module")
def pendulum_runs(tmp_path_factory):
    """Two a2c runs on Pendulum-v1 (registered in every process: spawn workers can build it)."""
    root = tmp_path_factory.mktemp("pend") / "results"
    for seed in (0, 1):
        train(RunSpec(env="Pendulum-v1", algo="a2c", seed=seed, timesteps=64, out=root,
                      overrides={"net_arch": [8]}, eval_freq=0, progress=False))
    return root


def _copy_run(src, dst):
    shutil.copytree(src, dst)
    return dst


def test_bad_run_folders_are_skipped_with_their_reason_and_the_rest_evaluated(tmp_path, toy_runs):
    root = tmp_path / "results"
    good = _copy_run(toy_runs / "results/ToyTarget-v0/ppo/seed0", root / "good")
    norm = tmp_path / "norm"
    train(RunSpec(env="ToyTarget-v0", algo="a2c", seed=0, timesteps=64, out=norm,
                  overrides={"net_arch": [8], "normalize": True}, eval_freq=0, progress=False))
    trunc = _copy_run(norm / "ToyTarget-v0/a2c/seed0", root / "trunc_vecnorm")
    data = (trunc / "vecnormalize.pkl").read_bytes()
    (trunc / "vecnormalize.pkl").write_bytes(data[: len(data) // 2])

    def edit(name, change):
        d = _copy_run(good, root / name)
        m = json.loads((d / "manifest.json").read_text())
        (d / "manifest.json").write_text(json.dumps(change(m)))

    edit("manifest_null", lambda m: None)
    edit("hp_null", lambda m: {**m, "hyperparams": None})
    edit("bad_env", lambda m: {**m, "env": "NoSuchEnv-v9"})
    edit("bad_algo", lambda m: {**m, "algo": "nosuchalgo"})
    out = evaluate_runs(root, episodes=2, out=tmp_path / "rep", progress=False)
    reasons = {Path(r).name: why for r, why in out.skipped}
    assert set(reasons) == {"trunc_vecnorm", "manifest_null", "hp_null", "bad_env", "bad_algo"}
    assert "vecnormalize.pkl does not load" in reasons["trunc_vecnorm"]
    assert "not a JSON object" in reasons["manifest_null"]
    assert '"hyperparams": null' in reasons["hp_null"]
    assert "unknown environment 'NoSuchEnv-v9'" in reasons["bad_env"]
    assert "unknown algorithm 'nosuchalgo'" in reasons["bad_algo"]
    assert set(out.episodes["run_dir"]) == {"good"} and len(out.episodes) == 2  # relative to --runs
    skipped = pd.read_csv(tmp_path / "rep" / "skipped.csv")
    assert len(skipped) == 5


@pytest.mark.parametrize("sweep, message", [
    ("nosuch=0,0.1", "ToyTarget-v0 has no task parameter 'nosuch'"),
    ("offset=0:0.8:0.1", "0.6 is outside ToyTarget-v0's range"),
    ("offset=nan,0.1", "with finite numbers"),
    ("offset=0:inf:0.1", "with finite numbers"),
    ("offset=0:0.4:1e-7", "has 4000001 values"),
])
def test_sweeps_are_checked_before_any_episode(tmp_path, toy_runs, toy_entry, sweep, message, monkeypatch):
    monkeypatch.setattr(E, "run_episodes", lambda *a, **k: pytest.fail("an episode ran"))
    with pytest.raises(UserError, match=message):
        evaluate_runs(toy_runs / "results", episodes=1, out=tmp_path / "rep", sweep=sweep, progress=False)
    assert not (tmp_path / "rep").exists()


def test_a_value_the_env_rejects_half_way_skips_the_whole_run(tmp_path, toy_runs, toy_entry, monkeypatch):
    import toy_env

    real_reset = toy_env.ToyTarget.reset

    def reset(self, *, seed=None, options=None):
        if (options or {}).get("offset", 0) > 0.15:
            raise ValueError("offset too large for this build")
        return real_reset(self, seed=seed, options=options)

    monkeypatch.setattr(toy_env.ToyTarget, "reset", reset)
    out = evaluate_runs(toy_runs / "results", episodes=1, out=tmp_path / "rep", sweep="offset=0:0.2:0.1",
                        progress=False)
    assert len(out.skipped) == 3 and "offset too large" in out.skipped[0][1]
    episodes = pd.read_csv(tmp_path / "rep" / "episodes.csv")
    skipped = pd.read_csv(tmp_path / "rep" / "skipped.csv")
    assert set(episodes["run_dir"]) & set(skipped["run_dir"]) == set()
    assert len(episodes) == 0


def test_table_set_is_swapped_in_whole(tmp_path, toy_runs, monkeypatch):
    rep = tmp_path / "rep"
    first = evaluate_runs(toy_runs / "results", episodes=2, out=rep, progress=False)
    old = {p.name: p.read_bytes() for p in first.files}

    # killed while writing the new set: the old set is untouched, the staging folder is dropped next time
    def die(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(T, "aggregate_table", die)
    with pytest.raises(KeyboardInterrupt):
        evaluate_runs(toy_runs / "results", episodes=3, out=rep, progress=False)
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in first.files} == old
    assert T.staging_folders(rep) == []  # the interrupted writer removed its own staging folder

    # killed after the first file of the new set was moved in: the next evaluate finishes the swap first
    real_replace = T.os.replace
    calls = []

    def replace_once(src, dst):
        if Path(src).parent.name.startswith(".evaluate.new-") and Path(dst).parent == rep:  # a move of the swap
            if calls:
                raise KeyboardInterrupt
            calls.append(dst)
        real_replace(src, dst)

    monkeypatch.setattr(T.os, "replace", replace_once)
    with pytest.raises(KeyboardInterrupt):
        evaluate_runs(toy_runs / "results", episodes=3, out=rep, progress=False)
    monkeypatch.undo()
    staging, = T.staging_folders(rep)
    assert len(calls) == 1 and (staging / T.COMPLETE).exists()
    T.recover(rep)
    episodes = pd.read_csv(rep / "episodes.csv")
    agg = pd.read_csv(rep / "aggregate.csv").set_index("algo")
    assert len(episodes) == 3 * 3 and agg.loc["ppo", "n_episodes"] == 6  # one consistent new set
    assert T.staging_folders(rep) == []


@pytest.mark.slow
def test_workers_give_the_same_episodes_and_one_line_per_run(tmp_path, pendulum_runs, capsys):
    one = evaluate_runs(pendulum_runs, episodes=2, out=tmp_path / "a", progress=True)
    lines1 = capsys.readouterr().out.strip().splitlines()
    two = evaluate_runs(pendulum_runs, episodes=2, out=tmp_path / "b", progress=True, workers=2)
    lines2 = capsys.readouterr().out.strip().splitlines()
    pd.testing.assert_frame_equal(one.episodes, two.episodes)
    assert len(lines1) == len(lines2) == 2 and all(l.startswith("evaluated ") for l in lines2)
    evaluate_runs(pendulum_runs, episodes=1, out=tmp_path / "c", progress=False, workers=2)
    assert capsys.readouterr().out == ""
    with pytest.raises(UserError, match="workers must be at least 1"):
        evaluate_runs(pendulum_runs, episodes=1, out=tmp_path / "d", workers=0)


def test_distance_is_end_minus_start_of_the_position_key_and_nan_without_one(tmp_path, pendulum_runs):
    import gymnasium as gym

    root = tmp_path / "hopper"
    train(RunSpec(env="Hopper-v5", algo="a2c", seed=0, timesteps=16, out=root,
                  overrides={"net_arch": [8]}, eval_freq=0, progress=False))
    run = load_run(root / "Hopper-v5/a2c/seed0")
    rows = run_episodes(run, 1)
    env = gym.make("Hopper-v5")
    obs, _ = env.reset(seed=TEST_SEED_BASE)
    x0, done = float(env.unwrapped.data.qpos[0]), False
    while not done:
        obs, _, term, trunc, _ = env.step(run.model.predict(run.normalize(obs), deterministic=True)[0])
        done = term or trunc
    assert rows[0]["distance"] == pytest.approx(float(env.unwrapped.data.qpos[0]) - x0)
    assert np.isfinite(rows[0]["distance"])
    out = evaluate_runs(pendulum_runs, episodes=1, out=tmp_path / "rep", progress=False)
    assert "distance" not in out.episodes or out.episodes["distance"].isna().all()
    assert "mean_distance is NaN for Pendulum-v1" in (tmp_path / "rep" / "aggregate.md").read_text()


def test_aggregate_std_is_ddof1_and_named():
    df = pd.DataFrame({"env": "E", "algo": "a", "seed": [0, 0, 1, 1], "return": [1.0, 3.0, 5.0, 9.0],
                       "length": [10, 10, 20, 20], "distance": [0.5, 1.5, np.nan, 2.0]})
    agg = T.aggregate_table(df).iloc[0]
    assert agg["std (ddof=1)"] == pytest.approx(np.std([1, 3, 5, 9], ddof=1))
    assert agg["seed_std (ddof=1)"] == pytest.approx(np.std([2.0, 7.0], ddof=1))
    assert agg["mean_length"] == 15 and agg["mean_distance"] == pytest.approx(4 / 3)


def test_budget_meaning_from_the_manifest():
    ppo = {"env": "Hopper-v5", "algo": "ppo", "timesteps": 20000, "steps_done": 20480,
           "hyperparams": {"n_steps": 512, "n_envs": 1}}
    trpo = {"env": "Hopper-v5", "algo": "trpo", "timesteps": 20000, "steps_done": 20480,
            "hyperparams": {"n_steps": 1024, "n_envs": 2}}
    sac = {"env": "Hopper-v5", "algo": "sac", "timesteps": 20000, "steps_done": 20000,
           "hyperparams": {"learning_starts": 10000, "train_freq": 1, "gradient_steps": 1}}
    small = {**sac, "steps_done": 3000, "timesteps": 3000}
    assert T.budget_meaning(ppo)["policy_updates"] == 40
    assert T.budget_meaning(trpo)["meaning"] == "10 policy updates (2048-step rollouts)"
    assert T.budget_meaning(sac)["gradient_steps"] == 10000
    assert T.budget_meaning(small)["meaning"].startswith("no gradient step")
    table = T.budget_table([ppo, {**ppo, "seed": 1}, sac])
    assert list(table["n_runs"]) == [1 + 1, 1] and list(table["algo"]) == ["ppo", "sac"]
    assert "20000-20480 environment steps" in T.budget_caption(table)
    # the same meaning on two envs is said once; different meanings on two envs name their env
    walker = {**ppo, "env": "Walker2d-v5"}
    assert T.budget_caption(T.budget_table([ppo, walker])).count("ppo") == 1
    longer = {**walker, "steps_done": 40960, "timesteps": 40000}
    cap = T.budget_caption(T.budget_table([ppo, longer]))
    assert "ppo on Hopper-v5: 40 policy updates" in cap and "ppo on Walker2d-v5: 80 policy updates" in cap


def test_evaluate_cli_on_a_file_is_one_line_error_and_writes_nothing(tmp_path):
    f = tmp_path / "runs.txt"
    f.write_text("x")
    r = subprocess.run([sys.executable, "-m", "bench", "evaluate", "--runs", str(f), "--report-dir", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().startswith("error: --runs") and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_eval_csv_records_success_of_each_evaluation_episode(tmp_path):
    """Envs reporting info['is_success'] get an is_success column in eval.csv, one flag per evaluation
    episode: on ToyLoose-v0 success means mean squared error < 0.2 over the 20 steps, i.e.
    return > -0.2 * length, so each row's flag can be checked against its own return."""
    res = train(RunSpec(env="ToyLoose-v0", algo="ppo", seed=3, timesteps=256, out=tmp_path,
                        overrides={"n_steps": 64, "net_arch": [8]}, eval_freq=64, eval_episodes=8, progress=False))
    ev = pd.read_csv(res.run_dir / "eval.csv")
    assert list(ev.columns) == ["timesteps", "episode", "return", "length", "is_success"]
    assert sorted(ev["timesteps"].unique()) == [0, 64, 128, 192, 256] and ev["is_success"].dtype == bool
    assert list(ev["is_success"]) == list(ev["return"] > -0.2 * ev["length"])
    assert ev["is_success"].any() and not ev["is_success"].all(), ev  # both outcomes occur
    assert list(res.evals.columns) == list(ev.columns)


def test_eval_csv_has_no_success_column_for_envs_without_it(tmp_path):
    res = train(RunSpec(env="Pendulum-v1", algo="ppo", seed=0, timesteps=128, out=tmp_path,
                        overrides={"n_steps": 64, "net_arch": [8]}, eval_freq=128, eval_episodes=1, progress=False))
    assert list(pd.read_csv(res.run_dir / "eval.csv").columns) == ["timesteps", "episode", "return", "length"]


def test_captions_state_the_test_seeds_used(tmp_path, toy_runs):
    """evaluate_runs(seed_base=...) wrote "test seeds 1000000+i" whatever the seeds."""
    out = evaluate_runs(toy_runs / "results", episodes=1, out=tmp_path / "rep", progress=False, seed_base=500)
    md = (tmp_path / "rep" / "test_rewards_ToyTarget-v0.md").read_text()
    assert "test seeds 500+i;" in md and "1000000" not in md
    assert len(out.episodes) == 3


def test_report_skips_a_run_whose_manifest_names_an_unknown_env_or_algo(tmp_path, toy_runs):
    """bench report read such runs (their scores could not be normalised, their models not loaded)."""
    import json
    import shutil

    from bench.report.data import load_runs

    root = tmp_path / "results"
    shutil.copytree(toy_runs / "results", root)
    for rel, key, value in (("ToyTarget-v0/ppo/seed1", "env", "Gone-v9"), ("ToyTarget-v0/a2c/seed0", "algo", "zzz")):
        path = root / rel / "manifest.json"
        path.write_text(json.dumps({**json.loads(path.read_text()), key: value}))
    rs = load_runs(root)
    broken = rs.problems[rs.problems["kind"] == "broken"].set_index("run_dir")["problem"]
    assert broken["ToyTarget-v0/ppo/seed1"].startswith("manifest names an unknown env (unknown environment 'Gone-v9'")
    assert broken["ToyTarget-v0/a2c/seed0"].startswith("manifest names an unknown algorithm (unknown algorithm 'zzz'")
    assert "unknown" not in broken["ToyTarget-v0/ppo/seed0"]  # (trained without evaluations: no eval.csv)


def test_full_disk_while_writing_the_tables_keeps_the_previous_set(tmp_path, toy_runs, monkeypatch):
    import errno

    import bench.tables as T

    rep = tmp_path / "rep"
    first = evaluate_runs(toy_runs / "results", episodes=1, out=rep, progress=False)
    old = {p.name: p.read_bytes() for p in first.files}

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(T, "aggregate_table", full)
    with pytest.raises(CommandFailed, match=r"no space left on the device of '.*rep' while writing the tables; the "
                                        r"previous tables there are untouched"):
        evaluate_runs(toy_runs / "results", episodes=2, out=rep, progress=False)
    assert {p.name: p.read_bytes() for p in first.files} == old and T.staging_folders(rep) == []


@pytest.mark.parametrize("workers", [1, 2])
def test_a_full_disk_while_evaluating_stops_in_one_line_and_keeps_the_tables(toy_runs, tmp_path, monkeypatch,
                                                                             capsys, workers):
    """A full disk in an evaluation worker is no reason to skip its run (issue 31): one line, exit 1,
    the same line in this process (one worker) and in the worker processes of bench.procs."""
    import errno
    import os

    from bench.cli import main

    out = tmp_path / "ev"
    args = ["evaluate", "--runs", str(toy_runs / "results"), "--episodes", "1", "--report-dir", str(out), "--quiet"]
    assert main(args) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}

    monkeypatch.setattr("bench.evaluate.EVALUATE_JOB", "worker_targets:on_full_disk")  # tests/worker_targets.py
    capsys.readouterr()
    assert main([*args, "--workers", str(workers)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: evaluating ToyTarget-v0/"), err
    assert f"{os.strerror(errno.ENOSPC)} writing 'shm/obs.npy'; free space or choose another --out" in err[0]
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before  # nothing half-written
