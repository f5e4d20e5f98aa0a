"""The checks every way of starting a run makes before anything is written: :func:`check_spec`
(names, budgets, counts and hyperparameters of a :class:`~bench.config.RunSpec`) and
:func:`exists_error` (the one message for a run folder that is already there).

``bench train`` (:func:`bench.train.train`) and the process pool that trains many specs
(:func:`bench.grid.pool.train_specs`) both call them, so a bad spec fails at once, with nothing
written, however it was started.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from bench.backend import check_backend, check_hyperparams
from bench.config import RunSpec, resolve_hyperparams, resolve_with_sources
from bench.errors import UserError
from bench.registry import AlgoEntry, EnvEntry, get_algo, get_env
from bench.runfolder import RunFolder
from bench.track import check_tracking

__all__ = ["check_spec", "check_tensorboard", "exists_error"]


def check_spec(spec: RunSpec) -> tuple[EnvEntry, AlgoEntry, dict[str, Any]]:
    """The env and algorithm entries and the resolved hyperparameters of ``spec``; raises
    :class:`UserError` for the first field that is out of range."""
    algo = get_algo(spec.algo)
    env = get_env(spec.env)
    algo.check_env(env)
    if not isinstance(spec.timesteps, int) or spec.timesteps <= 0:
        raise UserError(f"timesteps must be a positive integer, got {spec.timesteps}", settings=["timesteps"])
    if spec.eval_freq is not None and spec.eval_freq < 0:
        raise UserError(f"eval_freq must be >= 0 (0 disables evaluation), got {spec.eval_freq}", settings=["eval_freq"])
    if spec.eval_episodes is not None and spec.eval_episodes <= 0:
        raise UserError(f"eval_episodes must be positive, got {spec.eval_episodes}", settings=["eval_episodes"])
    if spec.checkpoint_freq is not None and spec.checkpoint_freq < 0:
        raise UserError(f"checkpoint_freq must be >= 1 step (0 turns step checkpoints off), "
                        f"got {spec.checkpoint_freq}", settings=["checkpoint_freq"])
    if not (isinstance(spec.checkpoint_minutes, (int, float)) and 0 <= spec.checkpoint_minutes < math.inf):
        raise UserError(f"checkpoint_minutes must be a finite number >= 0 (0 turns clock checkpoints off), "
                        f"got {spec.checkpoint_minutes}", settings=["checkpoint_minutes"])
    if spec.seed < 0:
        raise UserError(f"seed must be >= 0, got {spec.seed}", settings=["seed"])
    if not isinstance(spec.torch_threads, int) or spec.torch_threads < 1:
        raise UserError(f"torch_threads must be an integer >= 1 (torch threads of the run), got {spec.torch_threads}",
                        settings=["torch_threads"])
    check_backend(spec.backend, algo)
    hp = resolve_hyperparams(spec.algo, spec.env, spec.preset, spec.hyperparams_file, spec.overrides)
    if spec.backend != "sb3":  # the backend's class signatures decide what it takes (bench.backend)
        sources = resolve_with_sources(spec.algo, spec.env, spec.preset, spec.hyperparams_file, spec.overrides)
        check_hyperparams(algo, hp, spec.backend, {k: where for k, (_v, where) in sources.items()})
    if spec.tensorboard:
        check_tensorboard()
    check_tracking(spec)  # track: the store opened here, by the driver, before any worker writes to it
    return env, algo, hp


def exists_error(run_dir: Path) -> UserError:
    """The one message for a run folder that exists without resume/force
    (:meth:`bench.runfolder.RunFolder.exists_error`)."""
    return RunFolder(run_dir).exists_error()


def check_tensorboard() -> None:
    """A one-line error when SB3's TensorBoard output cannot work."""
    import importlib.util

    if importlib.util.find_spec("tensorboard") is None:
        raise UserError("tensorboard needs the TensorBoard package; install it with "
                        "`pip install tensorboard` (or `pip install -e .[tensorboard]`)", settings=["tensorboard"])

