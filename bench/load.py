"""``bench.load_run(path) -> (model, env)``: a finished run's model and its evaluation env, rebuilt as
the run saw it, for watching, sharing or evaluating a policy outside the suite.

The env is the registry entry's env (with the algorithm's own wrapper, e.g. CTO-RL's imitation
wrapper) in a Monitor and a one-env ``DummyVecEnv``, inside the run's ``VecNormalize`` statistics
when it normalised observations (``training=False``, rewards not normalised), so SB3's
``evaluate_policy(model, env)`` or a plain ``model.predict`` loop sees exactly the observations
the policy was trained on.  A model alone scores far below its run without these statistics.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.errors import UserError
from bench.runfolder import MANIFEST, RunFolder

__all__ = ["load_run"]


def load_run(path: str | Path, render_mode: str | None = None) -> tuple[Any, Any]:
    """The final model of the run folder ``path`` (loaded with its plain SB3 / sb3-contrib class on
    the CPU) and its vectorised evaluation env; ``render_mode`` (e.g. ``"rgb_array"``) goes to
    ``gymnasium.make``.  Raises :class:`UserError` for a folder that is not a finished run."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from bench.evaluate import load_run as load_model
    from bench.registry import get_algo, get_env
    from bench.vecenv import wrap_normalize

    run_dir = Path(path)
    folder = RunFolder(run_dir)
    if not folder.has_manifest():
        raise UserError(f"'{run_dir}' is not a run folder (no {MANIFEST}); pass a folder written by "
                        f"bench train, e.g. runs/results/Hopper-v5/ppo/seed0")
    try:
        loaded = load_model(run_dir)
    except ValueError as exc:
        raise UserError(f"cannot load run '{run_dir}': {exc}") from None
    manifest, hp = loaded.manifest, loaded.manifest.get("hyperparams") or {}
    entry, algo = get_env(manifest["env"]), get_algo(manifest["algo"])
    venv = DummyVecEnv([lambda: Monitor(algo.wrap_env(entry.make(render_mode=render_mode), hp, entry,
                                                      training=False))])
    env = wrap_normalize(venv, hp, folder.vecnormalize, training=False)
    return loaded.model, env
