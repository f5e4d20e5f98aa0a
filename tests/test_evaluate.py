"""bench evaluate: fixed test seeds, sweeps over a task parameter, success tables."""

import pandas as pd
import pytest

from bench.config import RunSpec
from bench.errors import UserError
from bench.evaluate import TEST_SEED_BASE, evaluate_runs, load_run, parse_sweep, run_episodes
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


def test_sweep_success_by_parameter(toy_runs):
    out = evaluate_runs(toy_runs / "results", episodes=4, out=toy_runs / "rep", sweep="offset=0:0.4:0.2",
                        progress=False)
    df = out.episodes
    assert sorted(df["offset"].unique()) == [0.0, 0.2, 0.4]
    assert len(df) == 3 * 3 * 4  # runs x values x episodes
    table = pd.read_csv(toy_runs / "rep" / "success_by_offset.csv")
    for _, row in table.iterrows():
        sub = df[(df["algo"] == row["algo"]) & (df["offset"] == row["offset"])]
        assert row["episodes"] == len(sub)
        assert row["successes"] == int(sub["is_success"].sum())
        assert row["success_rate"] == pytest.approx(sub["is_success"].mean())
    agg = pd.read_csv(toy_runs / "rep" / "aggregate.csv").set_index("algo")
    assert agg.loc["ppo", "n_seeds"] == 2 and agg.loc["a2c", "n_seeds"] == 1
    assert agg.loc["ppo", "n_episodes"] == 24


def test_parse_sweep():
    assert parse_sweep("height=0:0.4:0.05") == ("height", [round(0.05 * k, 10) for k in range(9)])
    assert parse_sweep("x=1,2.5") == ("x", [1.0, 2.5])
    with pytest.raises(UserError, match="--sweep must look like height=0:0.4:0.05"):
        parse_sweep("height=0:0.4")


def test_sweeping_a_parameter_the_env_ignores_skips_the_run(tmp_path):
    train(RunSpec(env="Pendulum-v1", algo="a2c", seed=0, timesteps=64, out=tmp_path / "r",
                  overrides={"net_arch": [8]}, eval_freq=0, progress=False))
    out = evaluate_runs(tmp_path / "r", episodes=1, out=tmp_path / "rep", sweep="height=0.1,0.2", progress=False)
    assert len(out.episodes) == 0
    assert "does not report 'height' in info" in out.skipped[0][1]


def test_missing_runs_folder_is_an_error(tmp_path):
    with pytest.raises(UserError, match="--runs folder .* does not exist"):
        evaluate_runs(tmp_path / "nope", episodes=2, out=tmp_path / "rep")
    with pytest.raises(UserError, match="--episodes must be positive"):
        evaluate_runs(tmp_path, episodes=0, out=tmp_path / "rep")
