"""CTO-RL (seed 000): PPO on a Laikago task with the imitation reward of a CTO buffer.

The registry entry ``cto-rl`` (bench/registry.py) is plain ``stable_baselines3:PPO`` (a saved
model loads with ``PPO.load``) plus three hooks read from here:

* ``HYPERPARAMS`` (``extra_keys``): the wrapper's hyperparameters, validated by bench.config
  like the others and never passed to PPO;
* :func:`validate` (``validator``): range checks and the buffer load, called by
  ``bench train`` / ``grid`` / ``tune`` before anything is written;
* :func:`wrap_env` (``env_wrapper``): the :class:`~bench.ctorl.imitation.CTOImitation`
  wrapper around every training, evaluation and test env.

The default buffer (``buffer: null``) is the committed seed-0 curricular buffer of the env's
task, shipped as package data in ``bench/ctorl/buffers/`` (copies of
``results/cto/<task>/curricular/buffer.{npz,json}``) and found by the ``env_id`` its manifest
records, so no env name is switched on here.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any

from bench.errors import UserError

BUFFER_DIR = Path(__file__).parent / "buffers"
CLOCKS = ("time", "space")  # the imitation wrapper's reference clocks (bench.ctorl.imitation)

HYPERPARAMS: dict[str, tuple[tuple, Any, str]] = {
    "w_imi": ((float,), 0.5, "imitation weight w_I in [0, 1]: r = w_I r_imi + (1 - w_I) r_task"),
    "buffer": ((str,), None, "CTO buffer (folder or buffer.npz); null = the committed seed-0 buffer of the task"),
    "start_tol": ((float,), 0.05, "m: the reference clock starts when the trunk is this close to s_0 (block-relative)"),
    "k_pose": ((float,), 5.0, "joint-angle kernel scale (motion_imitation 5)"),
    "k_vel": ((float,), 0.1, "joint-velocity kernel scale (motion_imitation 0.1)"),
    "k_ee": ((float,), 40.0, "foot-position kernel scale (motion_imitation 40)"),
    "k_root_pose": ((float,), 20.0, "trunk position/orientation kernel scale (motion_imitation 20)"),
    "k_root_vel": ((float,), 2.0, "trunk velocity kernel scale (motion_imitation 2)"),
    "rsi": ((bool,), False, "reference state initialisation at training resets (DeepMimic RSI)"),
    "rsi_prob": ((float,), 0.9, "with rsi: probability of starting in a reference state (motion_imitation 0.9)"),
    "residual": ((bool,), False, "residual actions: the env gets clip(reference action + policy action)"),
    "clock": ((str,), "time", "reference clock: time (one reference step per env step, seed 000) or space "
                              "(the reference state at the robot's block-relative x)"),
}


def default_buffer(env_id: str) -> Path:
    """The shipped seed-0 buffer whose manifest names ``env_id``."""
    for js in sorted(BUFFER_DIR.glob("*.json")):
        try:
            if json.loads(js.read_text()).get("env_id") == env_id:
                return js.with_suffix(".npz")
        except (OSError, ValueError):
            continue
    raise UserError(f"no shipped CTO buffer for env '{env_id}' in {BUFFER_DIR}; pass --set buffer=DIR "
                    f"(a folder written by `bench cto`)")


@lru_cache(maxsize=8)
def _load(path: str, mtime_ns: int):
    from bench.cto.buffer import load_buffer

    return load_buffer(path)


def load_for_env(hp: dict[str, Any], env_id: str):
    """The buffer the hyperparameters name (or the default one), checked to be ``env_id``'s task."""
    path = Path(hp["buffer"]) if hp.get("buffer") else default_buffer(env_id)
    npz = path / "buffer.npz" if path.is_dir() else path.with_suffix(".npz")
    if not npz.is_file() or not npz.with_suffix(".json").is_file():
        raise UserError(f"CTO buffer '{path}' not found (need buffer.npz and buffer.json); "
                        f"pass --set buffer=DIR with a folder written by `bench cto`")
    buf = _load(str(npz.resolve()), npz.stat().st_mtime_ns)
    if buf.env_id != env_id:
        raise UserError(f"CTO buffer '{path}' is for task '{buf.task}' ({buf.env_id}), not {env_id}; "
                        f"pass the buffer of this env's task or leave buffer unset")
    return buf


def params_from(hp: dict[str, Any]):
    from bench.ctorl.imitation import ImitationParams

    keys = ImitationParams.__dataclass_fields__
    return ImitationParams(**{k: hp.get(k, HYPERPARAMS[k][1]) for k in keys})


def validate(hp: dict[str, Any], env_entry) -> None:
    """One-line :class:`UserError` for out-of-range CTO-RL hyperparameters or an unusable buffer."""
    get = lambda k: hp.get(k, HYPERPARAMS[k][1])  # noqa: E731
    for key in ("w_imi", "rsi_prob"):
        if not 0.0 <= float(get(key)) <= 1.0:
            raise UserError(f"hyperparameter '{key}' must be in [0, 1], got {get(key)}; fix the value")
    for key in ("start_tol", "k_pose", "k_vel", "k_ee", "k_root_pose", "k_root_vel"):
        if not float(get(key)) > 0.0:
            raise UserError(f"hyperparameter '{key}' must be > 0, got {get(key)}; fix the value")
    if get("clock") not in CLOCKS:
        raise UserError(f"hyperparameter 'clock' must be one of {', '.join(CLOCKS)}, got {get('clock')!r}; "
                        "fix the value")
    if env_entry.family != "laikago":
        raise UserError(f"algorithm 'cto-rl' needs a Laikago task (LaikagoJumpUp-v0, LaikagoHurdle-v0), "
                        f"not '{env_entry.id}'; pick one of those envs")
    load_for_env(hp, env_entry.id)


def wrap_env(env, hp: dict[str, Any], env_entry, training: bool):
    """The registry's ``env_wrapper``: the imitation wrapper around ``env``."""
    from bench.ctorl.imitation import CTOImitation
    from envs.laikago import LaikagoEnv

    validate(hp, env_entry)
    if not isinstance(env.unwrapped, LaikagoEnv):
        raise UserError(f"cto-rl needs a Laikago env, got {type(env.unwrapped).__name__}; pick a Laikago task")
    return CTOImitation(env, load_for_env(hp, env_entry.id), params_from(hp), training=training)
