"""Ant-v5, Humanoid-v5, Swimmer-v5: registry entries with evaluation defaults, forward distance,
reference scores with their sources, and the zoo-tuned preset lines of every algorithm that has one."""

from __future__ import annotations

import pytest

from bench.config import resolve_hyperparams, resolve_with_sources
from bench.registry import ALGOS, ENVS
from bench.report.metrics import normalise
from bench.report.references import load_references, lookup

NEW_ENVS = ["Ant-v5", "Humanoid-v5", "Swimmer-v5"]
NO_PUBLIC_TUNING = {"vpg"}  # Spinning Up's defaults (the class's) on every env; no tuned line anywhere
GENERAL = [a for a, entry in ALGOS.items() if entry.families is None]


@pytest.mark.parametrize("env_id", NEW_ENVS)
def test_entry_has_eval_defaults_and_its_distance_key_is_reported(env_id):
    entry = ENVS[env_id]
    assert (entry.family, entry.eval_freq, entry.eval_episodes) == ("mujoco", 10_000, 5)
    env = entry.make()
    try:
        _obs, info = env.reset(seed=0)
        x0 = info[entry.distance_key]
        _obs, _r, _term, _trunc, info = env.step(env.action_space.sample())
        assert info[entry.distance_key] != x0  # the forward position moves, so tables get a distance
        assert env.spec.max_episode_steps == 1000
    finally:
        env.close()


@pytest.mark.parametrize("env_id", NEW_ENVS)
def test_reference_scores_name_their_source_and_normalise(env_id):
    row, key = lookup(load_references(), env_id)
    assert key == env_id
    assert row["reference_source"].startswith("rl-baselines3-zoo benchmark.md, TD3, " + env_id.replace("-v5", "-v3"))
    assert "100 random episodes" in row["random_note"]
    scores = normalise([row["random"], row["reference"]], row["random"], row["reference"])
    assert list(scores) == pytest.approx([0.0, 1.0])
    assert row["reference"] > row["random"] + 100


@pytest.mark.parametrize("env_id", NEW_ENVS)
@pytest.mark.parametrize("algo", GENERAL)
def test_tuned_lines_for_every_algorithm_with_public_settings(env_id, algo):
    hp = resolve_with_sources(algo, env_id)
    tuned = {k for k, (_v, where) in hp.items() if where == f"tuned.yaml envs.{env_id}.{algo}"}
    assert bool(tuned) == (algo not in NO_PUBLIC_TUNING), sorted(tuned)
    resolve_hyperparams(algo, env_id)  # incl. the algorithm's own checks


def test_zoo_values_on_the_new_envs():
    swimmer = {a: resolve_hyperparams(a, "Swimmer-v5")["gamma"] for a in ("ppo", "a2c", "sac", "td3", "trpo", "tqc")}
    assert swimmer == {"ppo": 0.9999, "a2c": 0.9999, "sac": 0.999, "td3": 0.9999, "trpo": 0.9999, "tqc": 0.999}
    ppo = resolve_hyperparams("ppo", "Swimmer-v5")
    assert (ppo["n_envs"], ppo["n_steps"], ppo["batch_size"], ppo["learning_rate"]) == (4, 1024, 256, 6e-4)
    humanoid = resolve_hyperparams("ppo", "Humanoid-v5")
    assert (humanoid["gamma"], humanoid["learning_rate"], humanoid["net_arch"]) == (
        0.95, 3.56987e-05, {"pi": [256, 256], "vf": [256, 256]})
    assert resolve_hyperparams("ppo-lstm", "Humanoid-v5")["n_steps"] == humanoid["n_steps"]
    assert resolve_hyperparams("td3", "Ant-v5")["net_arch"] == [400, 300]
    assert resolve_hyperparams("ppo", "Ant-v5")["normalize"] is True
