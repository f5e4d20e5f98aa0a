"""tqc, crossq and ppo-lstm (sb3-contrib): zoo-tuned preset lines, smoke training, models that load
with the plain sb3-contrib class, and test episodes that carry the recurrent policy's LSTM state."""

from __future__ import annotations

import gymnasium as gym
import pytest
import sb3_contrib
import torch.nn as nn
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv

from bench.config import RunSpec, model_kwargs, resolve_hyperparams, resolve_with_sources
from bench.errors import UserError
from bench.evaluate import TEST_SEED_BASE, evaluate_model_dir
from bench.registry import ALGOS
from bench.train import train

PLAIN = {"tqc": sb3_contrib.TQC, "crossq": sb3_contrib.CrossQ, "ppo-lstm": sb3_contrib.RecurrentPPO}
ENV = "Pendulum-v1"  # 200-step episodes: the cheapest continuous-action task
STEPS = 256


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("zoo-algos")
    return {algo: train(RunSpec(env=ENV, algo=algo, seed=0, timesteps=STEPS, out=root,
                                overrides=dict(ALGOS[algo].smoke, net_arch=[16]), eval_freq=128,
                                eval_episodes=1, progress=False))
            for algo in PLAIN}


def _reference_returns(model, episodes: int) -> list[float]:
    """SB3's own evaluate_policy (LSTM states and episode starts handled by SB3) on the test seeds."""
    venv = DummyVecEnv([lambda: gym.make(ENV)])
    returns = []
    for i in range(episodes):  # one episode per call, so episode i is reset with seed TEST_SEED_BASE + i
        venv.seed(TEST_SEED_BASE + i)
        r, _ = evaluate_policy(model, venv, n_eval_episodes=1, deterministic=True, return_episode_rewards=True,
                               warn=False)
        returns += r
    return returns


@pytest.mark.parametrize("algo", list(PLAIN))
def test_smoke_run_loads_with_plain_sb3_contrib_and_its_test_episodes_match_sb3(runs, algo):
    r = runs[algo]
    assert r.manifest["status"] == "complete" and r.manifest["algo_class"] == f"sb3_contrib:{PLAIN[algo].__name__}"
    model = PLAIN[algo].load(r.run_dir / "model.zip", device="cpu")
    assert type(model) is PLAIN[algo] and model.num_timesteps == r.manifest["steps_done"] == STEPS
    assert r.evals["timesteps"].tolist() == [0, 128, 256]
    ours = evaluate_model_dir(r.run_dir, episodes=2)["return"].tolist()
    assert ours == pytest.approx(_reference_returns(model, 2), rel=1e-5)


def test_recurrent_test_episodes_carry_the_lstm_state(runs):
    run_dir = runs["ppo-lstm"].run_dir
    model = sb3_contrib.RecurrentPPO.load(run_dir / "model.zip", device="cpu")
    assert model.policy.lstm_actor.hidden_size == 256  # an LSTM policy (MlpLstmPolicy, the registry default)
    ours = evaluate_model_dir(run_dir, episodes=1)["return"].iloc[0]
    # the same policy with its state dropped at every step (what a plain predict(obs) loop does) acts
    # differently, so the equality with SB3's evaluate_policy above is about the state, not luck
    env = gym.make(ENV)
    obs, _ = env.reset(seed=TEST_SEED_BASE)
    stateless, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(model.predict(obs, deterministic=True)[0])
        stateless += float(reward)
        done = terminated or truncated
    assert abs(stateless - ours) > 1e-3


def test_tuned_lines_follow_the_zoo_files():
    tqc = resolve_with_sources("tqc", "Hopper-v5")
    assert tqc["top_quantiles_to_drop_per_net"] == (5, "tuned.yaml envs.Hopper-v5.tqc")  # [zoo] tqc.yml Hopper-v4
    assert tqc["learning_starts"][0] == 10000 and tqc["tau"] == (0.005, "class default")
    walker = resolve_hyperparams("tqc", "BipedalWalker-v3")
    assert (walker["train_freq"], walker["gradient_steps"], walker["use_sde"], walker["net_arch"]) == (64, 64, True,
                                                                                                    [400, 300])
    cq = resolve_hyperparams("crossq", "Humanoid-v5")  # [zoo] crossq.yml &mujoco-defaults
    assert (cq["learning_starts"], cq["policy_delay"], cq["learning_rate"]) == (5000, 3, 1e-3)
    assert cq["net_arch"] == {"pi": [256, 256], "qf": [2048, 2048]}
    assert resolve_hyperparams("crossq", "Swimmer-v5")["gamma"] == 0.999
    lstm, ppo = resolve_hyperparams("ppo-lstm", "Hopper-v5"), resolve_hyperparams("ppo", "Hopper-v5")
    assert lstm["policy"] == "MlpLstmPolicy" and ppo["policy"] == "MlpPolicy"
    shared = set(lstm) & set(ppo) - {"policy"}  # zoo's ppo_lstm.yml Hopper-v4 is ppo.yml's line
    assert {k: lstm[k] for k in shared} == {k: ppo[k] for k in shared} and lstm["n_steps"] == 512


def test_crossq_tuned_critic_is_2048_wide():
    hp = resolve_hyperparams("crossq", "Hopper-v5")
    model = sb3_contrib.CrossQ(hp["policy"], gym.make("Hopper-v5"), device="cpu",
                               **model_kwargs("crossq", hp, action_dim=3))
    critic = [m.out_features for m in model.critic.modules() if isinstance(m, nn.Linear)]
    actor = [m.out_features for m in model.actor.modules() if isinstance(m, nn.Linear)]
    assert critic.count(2048) == 4 and 2048 not in actor  # two critics x two hidden layers


def test_sb3_preset_gives_recurrent_ppo_its_own_policy():
    hp = resolve_hyperparams("ppo-lstm", ENV, preset="sb3")
    assert (hp["policy"], hp["n_steps"], hp["batch_size"]) == ("MlpLstmPolicy", 128, 128)  # the class defaults
    model = sb3_contrib.RecurrentPPO(hp["policy"], gym.make(ENV), device="cpu", **model_kwargs("ppo-lstm", hp))
    assert model.policy.lstm_actor is not None


def test_top_quantiles_out_of_range_is_one_line_error():
    with pytest.raises(UserError, match=r"'top_quantiles_to_drop_per_net' \(--set\) = -1 is out of range; "
                                        r"use a value in \[0, inf\)"):
        resolve_hyperparams("tqc", "Hopper-v5", overrides={"top_quantiles_to_drop_per_net": -1})


def test_new_algorithms_tune_over_their_registry_spaces():
    from bench.tune.space import load_space

    assert set(load_space("tqc").params) == set(load_space("sac").params)
    assert set(load_space("ppo-lstm").params) == set(load_space("ppo").params)
    assert "tau" not in load_space("crossq").params and "policy_delay" in load_space("crossq").params
    with pytest.raises(UserError, match="unknown hyperparameter 'tau' for crossq"):
        resolve_hyperparams("crossq", "Hopper-v5", overrides={"tau": 0.01})
