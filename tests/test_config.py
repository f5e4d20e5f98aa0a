"""Hyperparameters as data: presets, layering, validation messages."""

import pytest
import yaml

from bench.config import algo_schema, model_kwargs, parse_set, resolve_hyperparams
from bench.errors import UserError
from bench.registry import ALGOS, ENVS

GYM_ENVS = ["BipedalWalker-v3", "HalfCheetah-v5", "Hopper-v5", "Walker2d-v5"]


@pytest.mark.parametrize("algo", [a for a, entry in ALGOS.items() if entry.families is None])  # cto-rl: tests/ctorl
@pytest.mark.parametrize("env", GYM_ENVS)
def test_tuned_preset_resolves_for_every_pair(algo, env):
    hp = resolve_hyperparams(algo, env)
    assert set(hp) == set(algo_schema(algo))
    kwargs = model_kwargs(algo, hp, action_dim=4)
    assert "n_envs" not in kwargs and "normalize" not in kwargs


def test_seed001_is_table1_exactly():
    table1 = {  # seeds/001 Table 1
        "ppo": {"learning_rate": 8.27e-4, "gamma": 0.96979, "gae_lambda": 0.92680, "ent_coef": 1.99e-5},
        "a2c": {"learning_rate": 5.64e-4, "gamma": 0.96685, "gae_lambda": 0.91653, "ent_coef": 1.04e-4},
        "sac": {"learning_rate": 2.52e-3, "gamma": 0.96667, "tau": 0.168},
        "td3": {"learning_rate": 9.78e-4, "gamma": 0.97857, "tau": 0.0488},
    }
    for algo, expected in table1.items():
        hp = resolve_hyperparams(algo, "BipedalWalker-v3", preset="seed001")
        for key, value in expected.items():
            assert hp[key] == pytest.approx(value, rel=0, abs=1e-12), (algo, key)


def test_seed001_td3_explores_with_normal_noise():
    """Not in Table 1; the preset writes down the reader's assumption (zoo's N(0, 0.1))."""
    from bench.config import model_kwargs

    hp = resolve_hyperparams("td3", "BipedalWalker-v3", preset="seed001")
    assert (hp["noise_type"], hp["noise_std"]) == ("normal", 0.1)
    noise = model_kwargs("td3", hp, action_dim=4)["action_noise"]
    assert type(noise).__name__ == "NormalActionNoise" and noise._sigma.tolist() == [0.1] * 4


def test_range_errors_name_key_value_and_range():
    from bench.config import RANGES

    assert str(RANGES["gamma"]) == "[0, 1]" and str(RANGES["tau"]) == "(0, 1]"
    assert str(RANGES["learning_rate"]) == "(0, inf)" and str(RANGES["n_steps"]) == "[1, inf)"
    with pytest.raises(UserError, match=r"^hyperparameter 'tau' \(--set\) = 0.0 is out of range; use a value in \(0, 1\]$"):
        resolve_hyperparams("sac", "Hopper-v5", overrides={"tau": 0})
    with pytest.raises(UserError, match=r"'log_std_init' \(--set\) = inf is not a finite number"):
        resolve_hyperparams("ppo", "Hopper-v5", overrides={"log_std_init": "inf"})
    # non-numeric values of numeric keys are left to their type rules
    assert resolve_hyperparams("sac", "Hopper-v5", overrides={"ent_coef": "auto_0.1"})["ent_coef"] == "auto_0.1"


def test_seed002_translation():
    vpg = resolve_hyperparams("vpg", "Hopper-v5", preset="seed002")
    assert vpg["learning_rate"] == 0.02 and vpg["vf_learning_rate"] == 1e-3 and vpg["vf_iters"] == 5
    assert vpg["net_arch"] == {"pi": [64, 64], "vf": [32, 32]} and vpg["activation_fn"] == "tanh"
    trpo = resolve_hyperparams("trpo", "Walker2d-v5", preset="seed002")
    assert trpo["target_kl"] == 0.01 and trpo["gamma"] == 0.99
    ppo = resolve_hyperparams("ppo", "HalfCheetah-v5", preset="seed002")
    assert ppo["n_steps"] // ppo["batch_size"] * ppo["n_epochs"] == 50  # TensorForce optimization_steps


def test_preset_without_pair_is_a_clear_error():
    with pytest.raises(UserError, match=r"preset 'seed001' has no hyperparameters for algo 'ppo' on 'Hopper-v5'"):
        resolve_hyperparams("ppo", "Hopper-v5", preset="seed001")
    with pytest.raises(UserError, match=r"unknown preset 'tunde': did you mean 'tuned'"):
        resolve_hyperparams("ppo", "Hopper-v5", preset="tunde")


def test_unknown_key_names_it_and_lists_valid_keys():
    with pytest.raises(UserError) as err:
        resolve_hyperparams("ppo", "Hopper-v5", overrides={"learnin_rate": 1e-3})
    msg = str(err.value)
    assert "unknown hyperparameter 'learnin_rate' for ppo" in msg
    assert "did you mean 'learning_rate'" in msg
    assert "n_steps" in msg and "gae_lambda" in msg and "\n" not in msg


def test_wrong_type_names_key_and_type():
    with pytest.raises(UserError, match=r"hyperparameter 'n_steps' \(--set\) must be int, got 'many'"):
        resolve_hyperparams("ppo", "Hopper-v5", overrides={"n_steps": "many"})
    with pytest.raises(UserError, match="'normalize'.*must be bool"):
        resolve_hyperparams("ppo", "Hopper-v5", overrides={"normalize": 3})
    with pytest.raises(UserError, match="activation_fn"):
        resolve_hyperparams("ppo", "Hopper-v5", overrides={"activation_fn": "sigmoidish"})
    # off-policy-only keys are not valid for on-policy algorithms
    with pytest.raises(UserError, match="unknown hyperparameter 'noise_std' for ppo"):
        resolve_hyperparams("ppo", "Hopper-v5", overrides={"noise_std": 0.2})


def test_set_values_are_yaml_and_coerced():
    over = parse_set(["learning_rate=3e-4", "net_arch=[32, 32]", "ent_coef=auto", "normalize=true"])
    assert over == {"learning_rate": "3e-4", "net_arch": [32, 32], "ent_coef": "auto", "normalize": True}
    hp = resolve_hyperparams("sac", "Hopper-v5", overrides=over | {"learning_rate": "3e-4"})
    assert hp["learning_rate"] == pytest.approx(3e-4) and hp["ent_coef"] == "auto" and hp["net_arch"] == [32, 32]
    with pytest.raises(UserError, match="overrides expects key=value"):
        parse_set(["learning_rate"])


def test_layering_file_then_set(tmp_path):
    f = tmp_path / "hp.yaml"
    f.write_text(yaml.safe_dump({"hyperparams": {"gamma": 0.95, "n_steps": 256}, "algo": "ppo", "value": 1.0}))
    hp = resolve_hyperparams("ppo", "Hopper-v5", hyperparams_file=f, overrides={"n_steps": 128})
    assert hp["gamma"] == 0.95 and hp["n_steps"] == 128
    assert hp["batch_size"] == 32  # from tuned.yaml envs.Hopper-v5.ppo
    bad = tmp_path / "bad.yaml"
    bad.write_text("gamma: [0.9\n")
    with pytest.raises(UserError, match="not valid YAML"):
        resolve_hyperparams("ppo", "Hopper-v5", hyperparams_file=bad)
    with pytest.raises(UserError, match="does not exist"):
        resolve_hyperparams("ppo", "Hopper-v5", hyperparams_file=tmp_path / "missing.yaml")


def test_linear_schedule_and_noise():
    hp = resolve_hyperparams("a2c", "BipedalWalker-v3")
    kw = model_kwargs("a2c", hp, 4)
    assert kw["learning_rate"](1.0) == pytest.approx(0.00096) and kw["learning_rate"](0.5) == pytest.approx(0.00048)
    kw = model_kwargs("td3", resolve_hyperparams("td3", "Hopper-v5"), 3)
    assert kw["action_noise"]._sigma.tolist() == [0.1, 0.1, 0.1]


def test_registry_lists_the_suite_entries():
    assert {"BipedalWalker-v3", "HalfCheetah-v5", "Hopper-v5", "Walker2d-v5"} <= set(ENVS)
    assert list(ALGOS) == ["vpg", "trpo", "ppo", "a2c", "sac", "td3", "cto-rl", "tqc", "crossq", "ppo-lstm"]


def test_sb3_preset_covers_a_new_registry_entry_without_a_line(monkeypatch):
    from bench import registry

    new = registry.AlgoEntry("ppo-copy", "stable_baselines3:PPO", "on_policy", "a new entry")
    monkeypatch.setitem(registry.ALGOS, "ppo-copy", new)
    hp = resolve_hyperparams("ppo-copy", "Hopper-v5", preset="sb3")
    assert hp["learning_rate"] == 3e-4 and hp["n_steps"] == 2048  # PPO's class defaults
    with pytest.raises(UserError, match="preset 'seed001' has no hyperparameters for algo 'ppo-copy'"):
        resolve_hyperparams("ppo-copy", "Hopper-v5", preset="seed001")
