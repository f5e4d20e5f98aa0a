"""Seed 001's final test: retrain the best configuration, run test episodes (Table 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.config import RunSpec
from bench.io import atomic_write_csv

TEST_SEED_OFFSET = 20_000


def evaluate_run(run_dir: Path, algo: str, env: str, seed: int, episodes: int):
    """Test episodes of a run folder's final model: bench.evaluate when present, else SB3's evaluate_policy."""
    import pandas as pd

    try:
        from bench.evaluate import evaluate_model_dir
    except ImportError:
        evaluate_model_dir = None
    if evaluate_model_dir is not None:
        df = evaluate_model_dir(run_dir, episodes)
        return df[["episode", "return", "length"]].reset_index(drop=True)

    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from bench.registry import get_algo, get_env

    model = get_algo(algo).load_class().load(str(run_dir / "model.zip"), device="cpu")
    venv = DummyVecEnv([lambda: Monitor(get_env(env).make())])
    if (run_dir / "vecnormalize.pkl").is_file():
        venv = VecNormalize.load(str(run_dir / "vecnormalize.pkl"), venv)
        venv.training, venv.norm_reward = False, False
    venv.seed(seed + TEST_SEED_OFFSET)
    returns, lengths = evaluate_policy(model, venv, n_eval_episodes=episodes, deterministic=True,
                                       return_episode_rewards=True, warn=False)
    venv.close()
    return pd.DataFrame({"episode": np.arange(len(returns)), "return": np.asarray(returns, dtype=float),
                         "length": lengths})


def final_test(study, best_file: Path, out: Path, timesteps: int, seed: int, episodes: int,
               report_folder: Path, train_fn=None):
    """Train the best file for ``timesteps`` with ``seed``; write test_rewards.csv; return the table."""
    if train_fn is None:
        from bench.train import train as train_fn
    a = study.user_attrs
    spec = RunSpec(env=a["env"], algo=a["algo"], seed=seed, timesteps=timesteps, preset=a.get("preset", "tuned"),
                   hyperparams_file=best_file, out=out, eval_freq=a.get("eval_freq"),
                   eval_episodes=a.get("eval_episodes"), force=True, progress=False, torch_threads=1)
    run_dir = Path(out) / a["env"] / a["algo"] / f"tune-{study.study_name}" / "final" / f"seed{seed}"
    result = train_fn(spec, run_dir=run_dir, extra_manifest={"tune": {"study": study.study_name, "final": True}})
    df = evaluate_run(result.run_dir, a["algo"], a["env"], seed, episodes)
    df.insert(0, "algo", a["algo"])
    df.insert(1, "env", a["env"])
    df["run_dir"] = str(result.run_dir)
    atomic_write_csv(report_folder / "test_rewards.csv", df)
    return df
