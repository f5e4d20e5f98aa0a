"""The vectorised environments of a run: training envs with one Monitor file each, the
evaluation env, VecNormalize statistics, and cutting monitor files back on resume.

Shared by :mod:`bench.train` (training and periodic evaluation); the file names are part of
the run-folder layout documented in CONTRIBUTING.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.io import atomic_write_text
from bench.registry import AlgoEntry, EnvEntry

__all__ = ["make_train_env", "make_eval_env", "monitor_name", "trim_monitors", "wrap_normalize"]


def make_train_env(env: EnvEntry, algo: AlgoEntry, hp: dict[str, Any], run_dir: Path, resume: bool):
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def factory(i: int):
        def _make():
            made = env.make(**(hp.get("train_env_kwargs") or {}))  # training aids: these envs only
            return Monitor(algo.wrap_env(made, hp, env, training=True), filename=str(run_dir / monitor_name(i)),
                           override_existing=not resume, info_keywords=env.info_keywords)

        return _make

    return DummyVecEnv([factory(i) for i in range(hp["n_envs"])])


def monitor_name(i: int) -> str:
    return "monitor.csv" if i == 0 else f"env{i}.monitor.csv"


def trim_monitors(run_dir: Path, n_envs: int, steps: int) -> None:
    """Cut each training env's monitor file back to the episodes finished by ``steps``
    (total over the ``n_envs`` envs, which step together), so a resumed run does not
    count the episodes after its checkpoint twice.  Written by hand: SB3's Monitor only
    overwrites or appends."""
    per_env = steps // n_envs
    for i in range(n_envs):
        path = run_dir / monitor_name(i)
        if not path.is_file():
            continue
        lines = path.read_text().splitlines(keepends=True)
        if len(lines) < 2:
            continue
        kept, total = lines[:2], 0  # the JSON comment line and the CSV header
        for line in lines[2:]:
            total += int(float(line.split(",")[1]))
            if total > per_env:
                break
            kept.append(line)
        atomic_write_text(path, "".join(kept))


def make_eval_env(env: EnvEntry, algo: AlgoEntry, hp: dict[str, Any]):
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: Monitor(algo.wrap_env(env.make(), hp, env, training=False))])


def wrap_normalize(venv, hp: dict[str, Any], path: Path | None, training: bool):
    """VecNormalize when the hyperparameters ask for it (loaded from ``path`` if given)."""
    if not hp.get("normalize"):
        return venv
    from stable_baselines3.common.vec_env import VecNormalize

    if path is not None and path.is_file():
        wrapped = VecNormalize.load(str(path), venv)
    else:
        wrapped = VecNormalize(venv, norm_obs=True, norm_reward=bool(hp.get("norm_reward", True)),
                               gamma=float(hp.get("gamma", 0.99)))
    wrapped.training = training
    if not training:
        wrapped.norm_reward = False
    return wrapped
