"""rl-zoo3 hyperparameter files through --hyperparams (bench.zoo), on unchanged copies of the zoo's
own files (tests/data/zoo, see its README)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch.nn as nn
import yaml

from bench.config import ACTIVATIONS, algo_schema, model_kwargs, resolve_hyperparams, resolve_with_sources
from bench.errors import UserError
from bench.paths import shown_path
from bench.zoo import ZooClass, default_budget, literal, zoo_layer
from bench.zoo import to_suite as _to_suite

ZOO = Path(__file__).parent / "data" / "zoo"


def _entry(algo: str, env: str) -> dict:
    return yaml.safe_load((ZOO / f"{algo}.yml").read_text())[env]


def to_suite(entry: dict, algo: str, where: str) -> dict:
    return _to_suite(entry, algo, where, algo_schema(algo), ACTIVATIONS)


def file_layer(path: Path, algo: str, env: str):
    return zoo_layer(path, algo, env, algo_schema(algo), ACTIVATIONS)


def _bench(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bench", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


# ------------------------------------------------------------------------------ literal
def test_literal_reads_the_zoo_policy_kwargs_of_hopper():
    text = _entry("ppo", "Hopper-v4")["policy_kwargs"]
    assert literal(text) == {"log_std_init": -2, "ortho_init": False, "activation_fn": nn.ReLU,
                             "net_arch": {"pi": [256, 256], "vf": [256, 256]}}


def test_literal_maps_activation_spellings_to_classes_and_keeps_other_classes_by_name():
    assert literal("dict(a=th.nn.Tanh, b=torch.nn.GELU, c=nn.ELU, d=(1, -2.5), e={'k': None})") == {
        "a": nn.Tanh, "b": nn.GELU, "c": nn.ELU, "d": (1, -2.5), "e": {"k": None}}
    value = literal(_entry("a2c", "atari")["policy_kwargs"])
    assert value["optimizer_class"] == ZooClass("RMSpropTFLike") and value["optimizer_kwargs"] == {"eps": 1e-5}


@pytest.mark.parametrize("text", ["__import__('os').system('touch pwned')", "dict(net_arch=[64] * 2)",
                                  "dict(**x)", "open('f')", "nn.Linear"])
def test_literal_refuses_anything_that_is_not_a_literal(text, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError) as err:
        literal(text)
    assert len(str(err.value).splitlines()) == 1 and not (tmp_path / "pwned").exists()


# -------------------------------------------------------------------------------- entries
def test_hopper_v5_takes_the_hopper_v4_entry_with_its_sources(capsys):
    full = resolve_with_sources("ppo", "Hopper-v5", "tuned", ZOO / "ppo.yml")
    where = f"{shown_path(ZOO / 'ppo.yml')} entry Hopper-v4 (rl-zoo3)"
    for key, value in {"gamma": 0.999, "n_steps": 512, "batch_size": 32, "learning_rate": 9.80828e-05,
                       "normalize": True, "activation_fn": "relu", "log_std_init": -2.0, "ortho_init": False,
                       "net_arch": {"pi": [256, 256], "vf": [256, 256]}}.items():
        assert full[key] == (value, where), key
    assert full["clip_range_schedule"] == (None, "suite default")
    assert "took the Hopper-v4 entry" in capsys.readouterr().err
    kw = model_kwargs("ppo", {k: v for k, (v, _w) in full.items()})
    assert kw["policy_kwargs"] == {"net_arch": {"pi": [256, 256], "vf": [256, 256]}, "activation_fn": nn.ReLU,
                                   "log_std_init": -2.0, "ortho_init": False}


def test_an_env_without_entry_takes_default_and_an_unknown_one_is_named(tmp_path):
    layer = file_layer(ZOO / "ppo.yml", "ppo", "Pusher-v5")
    assert layer == (f"{shown_path(ZOO / 'ppo.yml')} entry default (rl-zoo3)", {"policy": "MlpPolicy"})
    path = tmp_path / "tqc.yml"  # two real entries, no default
    path.write_text(yaml.safe_dump({env: _entry("tqc", env) for env in ("Hopper-v4", "Pendulum-v1")}))
    with pytest.raises(UserError, match=r"has no entry for Pusher-v5 .*; it has Hopper-v4, Pendulum-v1: "):
        file_layer(path, "tqc", "Pusher-v5")


def test_lin_schedules_become_linear_schedules_of_the_built_model():
    from stable_baselines3 import PPO

    hp = resolve_hyperparams("ppo", "CartPole-v1", "tuned", ZOO / "ppo.yml")
    assert (hp["learning_rate"], hp["learning_rate_schedule"]) == (0.001, "linear")
    assert (hp["clip_range"], hp["clip_range_schedule"]) == (0.2, "linear")
    import gymnasium as gym

    model = PPO(hp["policy"], gym.make("CartPole-v1"), device="cpu", **model_kwargs("ppo", hp))
    assert model.lr_schedule(0.5) == pytest.approx(0.0005) and model.lr_schedule(1.0) == pytest.approx(0.001)
    assert model.clip_range(0.25) == pytest.approx(0.05) and model.clip_range(1.0) == pytest.approx(0.2)
    from stable_baselines3.common.utils import LinearSchedule

    assert isinstance(model_kwargs("ppo", hp)["clip_range"], LinearSchedule)  # SB3's class, no suite import to load


def test_normalize_strings_and_extra_policy_kwargs():
    sac = to_suite(_entry("sac", "HumanoidBulletEnv-v0"), "sac", "sac.yml")
    assert (sac["normalize"], sac["norm_reward"]) == (True, False)
    tqc = to_suite({"policy_kwargs": _entry("tqc", "FetchReach-v1")["policy_kwargs"]}, "tqc", "tqc.yml")
    assert tqc == {"net_arch": [64, 64], "policy_kwargs_extra": {"n_critics": 1}}
    hp = resolve_hyperparams("tqc", "Pendulum-v1", "sb3", overrides={**tqc, "learning_starts": 0})
    from sb3_contrib import TQC
    import gymnasium as gym

    model = TQC("MlpPolicy", gym.make("Pendulum-v1"), device="cpu", **model_kwargs("tqc", hp))
    assert len(model.critic.q_networks) == 1 and model.critic.n_critics == 1


@pytest.mark.parametrize("algo,env,key", [("ppo", "CarRacing-v3", "env_wrapper"), ("tqc", "FetchReach-v1", "replay_buffer_class"),
                                          ("a2c", "atari", "env_wrapper")])
def test_keys_the_suite_cannot_honour_are_refused_by_name(algo, env, key):
    with pytest.raises(UserError, match=rf"rl-zoo3 key '{key}' \({algo}.yml\) cannot be honoured"):
        to_suite(_entry(algo, env), algo, f"{algo}.yml")


def test_other_classes_and_unknown_activations_are_refused():
    entry = {k: v for k, v in _entry("a2c", "atari").items() if k not in ("env_wrapper", "frame_stack")}
    with pytest.raises(UserError, match=r"optimizer_class=RMSpropTFLike cannot be honoured"):
        to_suite(entry, "a2c", "a2c.yml")
    with pytest.raises(UserError, match=r"activation nn.SiLU is not one the suite builds"):
        to_suite({"policy_kwargs": "dict(activation_fn=nn.SiLU)"}, "ppo", "x.yml")


def test_default_budget_is_n_timesteps_of_the_entry():
    assert default_budget(ZOO / "ppo.yml", "Pendulum-v1") == 100_000
    assert default_budget(ZOO / "sac.yml", "Hopper-v5") == 1_000_000
    with pytest.raises(UserError, match="timesteps is required"):
        default_budget(None, "Pendulum-v1")


# ------------------------------------------------------------------------------------ CLI
@pytest.mark.slow  # a subprocess that trains (~13 s on 2 cores)
def test_train_from_a_zoo_entry_records_its_budget_and_sources(tmp_path):
    data = yaml.safe_load((ZOO / "ppo.yml").read_text())
    data["Pendulum-v1"]["n_timesteps"] = 512  # the real entry, with a test-sized budget
    path = tmp_path / "ppo.yml"
    path.write_text(yaml.safe_dump(data))
    proc = _bench("train", "--algo", "ppo", "--env", "Pendulum-v1", "--hyperparams", str(path),
                  "--set", "n_steps=64", "--set", "n_epochs=1", "--eval-freq", "256", "--eval-episodes", "1",
                  "--out", str(tmp_path / "out"), "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert f"note: budget 512 steps: n_timesteps of {path} entry Pendulum-v1" in proc.stderr
    m = json.loads((tmp_path / "out" / "Pendulum-v1" / "ppo" / "seed0" / "manifest.json").read_text())
    assert m["timesteps"] == 512 and m["steps_done"] == 512 and m["status"] == "complete"
    hp, src = m["hyperparams"], m["hyperparams_sources"]
    assert (hp["n_envs"], hp["gamma"], hp["use_sde"], hp["n_steps"]) == (4, 0.9, True, 64)
    assert src["gamma"] == src["use_sde"] == src["n_envs"] == "ppo.yml entry Pendulum-v1 (rl-zoo3)"  # relative to cwd
    assert src["n_steps"] == "--set" and src["vf_coef"] == "class default" and src["normalize"] == "suite default"


@pytest.mark.slow  # two subprocesses (~11 s on 2 cores)
def test_train_refuses_a_wrapper_entry_and_an_unknown_key_in_one_line(tmp_path):
    proc = _bench("train", "--algo", "ppo", "--env", "CarRacing-v3", "--hyperparams", str(ZOO / "ppo.yml"),
                  "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2 and not (tmp_path / "out").exists()
    assert proc.stderr.strip().splitlines()[-1] == (
        f"error: rl-zoo3 key 'env_wrapper' ({shown_path(ZOO / 'ppo.yml')} entry CarRacing-v3 (rl-zoo3)) cannot be honoured: "
        "the suite wraps envs through its registry entry (a wrapper per algorithm), not per file; "
        "remove it from a copy of the entry")
    data = {"Pendulum-v1": {**_entry("ppo", "Pendulum-v1"), "n_evaluations": 5}}
    path = tmp_path / "ppo.yml"
    path.write_text(yaml.safe_dump(data))
    proc = _bench("train", "--algo", "ppo", "--env", "Pendulum-v1", "--hyperparams", str(path),
                  "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2 and not (tmp_path / "out").exists()
    err = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(err) == 1 and "unknown key 'n_evaluations' in rl-zoo3 ppo.yml entry Pendulum-v1" in err[0]


def test_a_zoo_file_of_another_algorithm_is_refused(tmp_path):
    proc = _bench("train", "--algo", "sac", "--env", "Pendulum-v1", "--hyperparams", str(ZOO / "ppo.yml"),
                  "--timesteps", "100", "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2 and not (tmp_path / "out").exists()
    assert f"error: '{ZOO / 'ppo.yml'}' is rl-zoo3's file for ppo, not sac" in proc.stderr
