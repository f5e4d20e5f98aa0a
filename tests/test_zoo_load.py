"""bench.load_run(path) -> (model, env): the env rebuilt with the run's VecNormalize statistics gives
the run's own test episodes back, through SB3's evaluate_policy."""

from __future__ import annotations

import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecNormalize

import bench
from bench.config import RunSpec
from bench.errors import UserError
from bench.evaluate import TEST_SEED_BASE, evaluate_model_dir
from bench.train import train


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    spec = RunSpec(env="Pendulum-v1", algo="ppo", seed=0, timesteps=512, out=tmp_path_factory.mktemp("load"),
                   overrides={"n_steps": 256, "batch_size": 64, "n_epochs": 2, "net_arch": [16], "normalize": True},
                   eval_freq=0, progress=False)
    return train(spec)


def test_load_run_replays_the_runs_test_episodes(run):
    model, env = bench.load_run(run.run_dir)
    assert type(model) is PPO and model.num_timesteps == 512
    assert isinstance(env, VecNormalize) and env.training is False and env.norm_reward is False
    saved = VecNormalize.load(str(run.run_dir / "vecnormalize.pkl"), env.venv)
    assert (env.obs_rms.mean == saved.obs_rms.mean).all() and env.obs_rms.count == saved.obs_rms.count > 1
    returns = []
    for i in range(3):
        env.seed(TEST_SEED_BASE + i)  # bench evaluate's test seeds
        r, _ = evaluate_policy(model, env, n_eval_episodes=1, deterministic=True, return_episode_rewards=True)
        returns += r
    assert returns == pytest.approx(evaluate_model_dir(run.run_dir, episodes=3)["return"].tolist(), rel=1e-5)
    # the policy sees normalised observations: without the statistics it would act otherwise
    env.seed(TEST_SEED_BASE)
    normalised = env.reset()
    env.venv.seed(TEST_SEED_BASE)
    raw = env.venv.reset()
    env.close()
    assert abs(normalised - raw).max() > 0.1
    assert abs(model.predict(normalised, deterministic=True)[0] - model.predict(raw, deterministic=True)[0]).max() > 0


def test_load_run_errors_name_the_folder(tmp_path, run):
    with pytest.raises(UserError, match=r"is not a run folder \(no manifest.json\); pass a folder written by bench train"):
        bench.load_run(tmp_path)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "manifest.json").write_text((run.run_dir / "manifest.json").read_text())
    with pytest.raises(UserError, match=r"cannot load run '.*broken': no final model.zip"):
        bench.load_run(broken)
