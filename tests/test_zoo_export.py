"""bench export --format zoo (bench.export): rl-zoo3's layout, read back by bench.zoo and played by
rl-zoo3's own enjoy."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from bench.config import ACTIVATIONS, RunSpec, algo_schema
from bench.errors import UserError
from bench.export import export_zoo, zoo_algo
from bench.zoo import to_suite

pytestmark = pytest.mark.slow  # trains a run and starts rl-zoo3 in a subprocess


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    from bench.train import train

    out = tmp_path_factory.mktemp("runs")
    spec = RunSpec(env="Pendulum-v1", algo="ppo", timesteps=1024, preset="sb3", out=out, eval_freq=512,
                   eval_episodes=2, progress=False,
                   overrides={"normalize": True, "n_steps": 256, "n_epochs": 2, "net_arch": [32, 32],
                              "activation_fn": "relu", "learning_rate_schedule": "linear"})
    return train(spec).run_dir


def _bench(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bench", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def test_export_writes_the_zoo_layout_and_a_model_card(run_dir, tmp_path):
    proc = _bench("export", str(run_dir), "--format", "zoo", "--out", str(tmp_path / "zoo"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    exp = tmp_path / "zoo" / "ppo" / "Pendulum-v1_1"
    assert sorted(p.relative_to(exp).as_posix() for p in exp.rglob("*")) == [
        "Pendulum-v1", "Pendulum-v1.zip", "Pendulum-v1/args.yml", "Pendulum-v1/config.yml",
        "Pendulum-v1/vecnormalize.pkl", "README.md", "eval.csv", "manifest.json"]
    assert (exp / "Pendulum-v1.zip").read_bytes() == (run_dir / "model.zip").read_bytes()
    assert (exp / "Pendulum-v1" / "vecnormalize.pkl").read_bytes() == (run_dir / "vecnormalize.pkl").read_bytes()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    config = yaml.safe_load((exp / "Pendulum-v1" / "config.yml").read_text())
    assert config == {"learning_rate": "lin_0.0003", "n_envs": 1, "n_epochs": 2, "n_steps": 256, "n_timesteps": 1024,
                      "normalize": "dict(norm_obs=True, norm_reward=True)", "policy": "MlpPolicy",
                      "policy_kwargs": "dict(net_arch=[32, 32], activation_fn=nn.ReLU)"}
    back = to_suite(config, "ppo", "config.yml", algo_schema("ppo"), ACTIVATIONS)  # what --hyperparams reads
    assert all(manifest["hyperparams"][k] == v for k, v in back.items()), back
    args = yaml.safe_load((exp / "Pendulum-v1" / "args.yml").read_text())
    assert (args["env"], args["algo"], args["env_kwargs"], args["n_timesteps"]) == ("Pendulum-v1", "ppo", None, 1024)
    card = (exp / "README.md").read_text()
    last = [float(x.split(",")[2]) for x in (run_dir / "eval.csv").read_text().splitlines()[1:] if x.startswith("1024,")]
    assert f"mean return {np.mean(last):.2f} +- {np.std(last, ddof=1):.2f} (std ddof=1) over 2 episodes" in card
    assert "Evaluated every 512 steps with 2 episodes each (3 evaluations in eval.csv" in card
    assert f"| git commit | {manifest['git_commit']} |" in card
    assert "| n_steps | `256` | --set |" in card and "| gamma | `0.99` | class default |" in card
    assert f"python -m rl_zoo3.enjoy --algo ppo --env Pendulum-v1 -f {tmp_path / 'zoo'} --exp-id 1" in card


def test_rl_zoo3_enjoy_plays_the_export_with_the_suite_returns(run_dir, tmp_path):
    pytest.importorskip("rl_zoo3")
    import bench
    from stable_baselines3.common.evaluation import evaluate_policy

    export_zoo(run_dir, tmp_path / "zoo")
    proc = subprocess.run([sys.executable, "-m", "rl_zoo3.enjoy", "--algo", "ppo", "--env", "Pendulum-v1", "-f",
                           str(tmp_path / "zoo"), "--exp-id", "1", "--no-render", "-n", "1000", "--num-threads", "1"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    zoo_returns = [float(x) for x in re.findall(r"^Episode Reward: (-?[\d.]+)$", proc.stdout, re.M)]
    assert len(zoo_returns) == 5  # 1000 steps of 200-step episodes
    model, env = bench.load_run(run_dir)  # the suite's env: VecNormalize statistics, training=False
    env.seed(0)  # enjoy's --seed default
    ours, _ = evaluate_policy(model, env, n_eval_episodes=5, deterministic=True, return_episode_rewards=True)
    np.testing.assert_allclose(zoo_returns, ours, atol=0.006)
    mean = float(re.search(r"^Mean reward: (-?[\d.]+)", proc.stdout, re.M).group(1))
    assert mean == pytest.approx(np.mean(ours), abs=0.006)


def test_export_refuses_an_existing_experiment_and_unfinished_or_unknown_runs(run_dir, tmp_path):
    target = export_zoo(run_dir, tmp_path / "zoo")
    before = sorted(p.name for p in target.parent.iterdir())
    proc = _bench("export", str(run_dir), "--out", str(tmp_path / "zoo"), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.strip() == (
        f"error: '{target}' already exists; pass another --exp-id or --out, or remove it")
    assert sorted(p.name for p in target.parent.iterdir()) == before
    assert export_zoo(run_dir, tmp_path / "zoo", exp_id=2).name == "Pendulum-v1_2"
    broken = tmp_path / "broken"
    broken.mkdir()
    m = json.loads((run_dir / "manifest.json").read_text())
    (broken / "manifest.json").write_text(json.dumps({**m, "status": "running"}))
    with pytest.raises(UserError, match="is not finished .status running, model.zip missing"):
        export_zoo(broken, tmp_path / "zoo2")
    assert not (tmp_path / "zoo2").exists()
    for algo in ("vpg", "cto-rl"):
        with pytest.raises(UserError, match=f"{algo} runs cannot be exported for rl-zoo3"):
            zoo_algo(algo)
    assert zoo_algo("ppo-lstm") == "ppo_lstm"
