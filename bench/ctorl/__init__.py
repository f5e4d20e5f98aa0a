"""CTO-RL (paper 000): PPO on a Laikago task with the imitation reward of a CTO buffer.

The registry entry ``cto-rl`` (bench/registry.py) is plain ``stable_baselines3:PPO`` (a saved
model loads with ``PPO.load``) plus three hooks read from here:

* ``HYPERPARAMS`` (``extra_keys``): the wrapper's hyperparameters, validated by bench.config
  like the others and never passed to PPO;
* :func:`validate` (``validator``): range checks and the buffer load, called by
  ``bench train`` / ``grid`` / ``tune`` before anything is written;
* :func:`wrap_env` (``env_wrapper``): the imitation wrapper around every training, evaluation and
  test env, of the version the ``imitation`` hyperparameter names: ``v2``
  (:class:`~bench.ctorl.imitation_v2.ImitationV2`, the default for new runs) or ``v1``
  (:class:`~bench.ctorl.imitation.CTOImitation`, the paper 000 campaign's). A manifest without the
  key (every run before v2) rebuilds v1, so committed runs evaluate as before; ``rsi`` / ``rsi_prob``
  ``null`` take the version's default (v1 off / 0.9, v2 on / 0.5) and committed manifests record
  their values.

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
    "imitation": ((str,), "v2", "imitation wrapper: v2 (bench.ctorl.imitation_v2) or v1 (bench.ctorl.imitation, "
                                "the paper 000 campaign's; a manifest without this key is v1)"),
    "w_imi": ((float,), 0.5, "imitation weight w_I in [0, 1]: r = w_I r_imi + (1 - w_I) r_task"),
    "buffer": ((str,), None, "CTO buffer (folder or buffer.npz); null = the committed seed-0 buffer of the task"),
    "start_tol": ((float,), 0.05, "m: the reference clock starts when the trunk is this close to s_0 (block-relative)"),
    "k_pose": ((float,), 5.0, "joint-angle kernel scale (motion_imitation 5)"),
    "k_vel": ((float,), 0.1, "joint-velocity kernel scale (motion_imitation 0.1)"),
    "k_ee": ((float,), 40.0, "foot-position kernel scale (motion_imitation 40)"),
    "k_root_pose": ((float,), 20.0, "trunk position/orientation kernel scale (motion_imitation 20)"),
    "k_root_vel": ((float,), 2.0, "trunk velocity kernel scale (motion_imitation 2)"),
    "rsi": ((bool, type(None)), None, "reference state initialisation at training resets (DeepMimic RSI); "
                                      "null = the version's default (v1 off, v2 on)"),
    "rsi_prob": ((float, type(None)), None, "with rsi: probability of starting in a reference state; null = the "
                                            "version's default (v1 0.9 as motion_imitation, v2 0.5)"),
    "residual": ((bool,), False, "residual actions: the env gets clip(reference action + policy action)"),
    "clock": ((str,), "time", "reference clock: time (one reference step per env step, paper 000) or space "
                              "(the reference state at the robot's block-relative x); v1 only"),
    # v2 only (bench.ctorl.imitation_v2); v1 ignores them and its k_* scales are v1 only
    "handover": ((int,), 10, "v2: the clock starts at the nearest reference phase in 0..handover steps"),
    "et_dist": ((float,), 0.3, "v2: early termination when the trunk is this far (m) from the reference's"),
    "et_rot": ((float,), 0.8, "v2: early termination when the trunk orientation is this far (rad) off"),
    "kernel_at_step": ((float,), 0.5, "v2: each kernel's value at the reference's mean consecutive-frame error"),
    "task_bound": ((float,), 1.0, "v2: the task reward is clipped to +-task_bound while imitating"),
    "future": ((list,), [1, 5, 10], "v2: reference frames (steps ahead of the clock) in the observation"),
    "reset_height": ((float, type(None)), None, "v2: fixed block height at training resets (null = the env's)"),
    "reset_x": ((float, type(None)), None, "v2: fixed block distance at training resets (null = the env's)"),
    "episode_after": ((int, type(None)), None, "v2: truncate training episodes this many steps after the "
                                               "reference's end (null = the env's episode end)"),
    "residual_scale": ((float,), 1.0, "v2, with residual: the policy's action is scaled by this while the "
                                      "reference runs (clip(a_ref + scale a)), so exploration noise does not "
                                      "swamp the reference; 1 elsewhere"),
    "approach_task": ((bool,), True, "v2, approach stop: pay the task reward during the approach too (false: "
                                     "only w_imi r_app, so running fast or past the spot earns nothing)"),
    "stop_shape": ((str,), "gate", "v2, approach stop: the approach reward's shape, gate (bench.ctorl.approach's "
                                   "g ((1 - h) + h s p)) or bonus (g (1 + h s p) / 2: never lower nearer the spot)"),
    "curriculum_approach_only": ((bool,), False, "v2: training episodes that start inside the reference (RSI, or "
                                                 "handed over at reset) do not move the env's curricula (the "
                                                 "distance curriculum then measures the approach)"),
    "stages": ((list, type(None)), None, "v2: the buffer stages used as references, by height (null = all nine); "
                                         "a block takes the lowest listed stage at or above its height, else "
                                         "the highest listed"),
    "approach": ((str,), "run", "v2: run (the hand-over fires as the trunk reaches the reference's start x) or "
                                "stop (bench.ctorl.approach: reward toward the start state, hand-over only at "
                                "the start spot at rest, training episodes that run past it end)"),
    "stop_tol": ((float,), 0.1, "v2, approach stop: m, hand-over distance to the start spot; past it by more, "
                                "a training episode ends"),
    "stop_speed": ((float,), 0.3, "v2, approach stop: m/s, hand-over speed error against the start's; the "
                                  "speed kernel's scale"),
    "stop_scale": ((float,), 1.0, "v2, approach stop: m, length of the distance-to-spot kernel"),
    "stop_near": ((float,), 0.5, "v2, approach stop: m, distance from the spot where the speed and pose "
                                 "kernels come in"),
}
STOP_KEYS = ("stop_tol", "stop_speed", "stop_scale", "stop_near")  # the numeric ones
STOP_ONLY = (*STOP_KEYS, "stop_shape", "approach_task")  # meaningful only with approach: stop
VERSIONS = ("v1", "v2")
_V1_DEFAULTS = {"rsi": False, "rsi_prob": 0.9}
_ONLY = {"v1": ("k_pose", "k_vel", "k_ee", "k_root_pose", "k_root_vel"),  # v2 calibrates its scales
         "v2": ("handover", "et_dist", "et_rot", "kernel_at_step", "task_bound", "future", "reset_height",
                "reset_x", "episode_after", "stages", "residual_scale", "approach", *STOP_ONLY,
                "curriculum_approach_only")}


def default_buffer(env_id: str) -> Path:
    """The shipped seed-0 buffer whose manifest names ``env_id``."""
    for js in sorted(BUFFER_DIR.glob("*.json")):
        try:
            if json.loads(js.read_text()).get("env_id") == env_id:
                return js.with_suffix(".npz")
        except (OSError, ValueError):
            continue
    raise UserError(f"no shipped CTO buffer for env '{env_id}' in {BUFFER_DIR}; pass overrides buffer=DIR "
                    f"(a folder written by `bench cto`)", settings=["overrides"])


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
                        f"pass overrides buffer=DIR with a folder written by `bench cto`", settings=["overrides"])
    buf = _load(str(npz.resolve()), npz.stat().st_mtime_ns)
    if buf.env_id != env_id:
        raise UserError(f"CTO buffer '{path}' is for task '{buf.task}' ({buf.env_id}), not {env_id}; "
                        f"pass the buffer of this env's task or leave buffer unset")
    return buf


def stage_indices(hp: dict[str, Any], buf) -> tuple[int, ...] | None:
    """The buffer stage indices hyperparameter ``stages`` names by height (None: all), or a UserError."""
    hs = hp.get("stages")
    if hs is None:
        return None
    have = [round(float(h), 6) for h in buf.heights]
    if not hs or not all(isinstance(h, (int, float)) and not isinstance(h, bool) for h in hs):
        raise UserError(f"hyperparameter 'stages' must be a non-empty list of stage heights or null, got {hs!r}; "
                        f"e.g. overrides stages=[0.3,0.4]", settings=["overrides"])
    missing = [h for h in hs if round(float(h), 6) not in have]
    if missing:
        raise UserError(f"hyperparameter 'stages' names heights {missing} that the buffer has no stage for "
                        f"(its stages: {', '.join(f'{h:g}' for h in have)}); fix the list", settings=["overrides"])
    return tuple(sorted({have.index(round(float(h), 6)) for h in hs}))


def version(hp: dict[str, Any]) -> str:
    """The wrapper version the hyperparameters name; v1 when the key is absent (manifests before v2)."""
    return hp.get("imitation", "v1")


def params_from(hp: dict[str, Any]):
    """The v1 wrapper's ImitationParams (``null`` rsi / rsi_prob: v1's defaults)."""
    from bench.ctorl.imitation import ImitationParams

    vals = {k: hp.get(k, HYPERPARAMS[k][1]) for k in ImitationParams.__dataclass_fields__}
    return ImitationParams(**{k: _V1_DEFAULTS[k] if v is None and k in _V1_DEFAULTS else v for k, v in vals.items()})


def validate(hp: dict[str, Any], env_entry) -> None:
    """One-line :class:`UserError` for out-of-range CTO-RL hyperparameters or an unusable buffer."""
    get = lambda k: hp.get(k, HYPERPARAMS[k][1])  # noqa: E731
    if version(hp) not in VERSIONS:
        raise UserError(f"hyperparameter 'imitation' must be one of {', '.join(VERSIONS)}, got {version(hp)!r}; "
                        "fix the value")
    for key in ("w_imi", "rsi_prob"):
        if get(key) is not None and not 0.0 <= float(get(key)) <= 1.0:
            raise UserError(f"hyperparameter '{key}' must be in [0, 1], got {get(key)}; fix the value")
    if not 0.0 < float(get("kernel_at_step")) < 1.0:
        raise UserError(f"hyperparameter 'kernel_at_step' must be in (0, 1), got {get('kernel_at_step')}; fix the value")
    if get("episode_after") is not None and int(get("episode_after")) < 1:
        raise UserError(f"hyperparameter 'episode_after' must be >= 1 step or null, got {get('episode_after')}; "
                        "fix the value")
    if int(get("handover")) < 0:
        raise UserError(f"hyperparameter 'handover' must be >= 0 reference steps, got {get('handover')}; fix the value")
    fut = get("future")
    if not fut or not all(isinstance(o, int) and not isinstance(o, bool) and o >= 1 for o in fut):
        raise UserError(f"hyperparameter 'future' must be a non-empty list of steps >= 1, got {fut!r}; "
                        "e.g. overrides future=[1,5,10]", settings=["overrides"])
    from envs import TASK_PARAM_RANGES

    for key, param in (("reset_height", "height"), ("reset_x", "x")):
        lo, hi = TASK_PARAM_RANGES[param]
        if get(key) is not None and not lo <= float(get(key)) <= hi:
            raise UserError(f"hyperparameter '{key}' must be in [{lo}, {hi}] (the env's {param} range), "
                            f"got {get(key)}; fix the value")
    for key in ("start_tol", "k_pose", "k_vel", "k_ee", "k_root_pose", "k_root_vel", "et_dist", "et_rot",
                "task_bound", "residual_scale"):
        if not float(get(key)) > 0.0:
            raise UserError(f"hyperparameter '{key}' must be > 0, got {get(key)}; fix the value")
    from bench.ctorl.approach import APPROACHES

    if get("approach") not in APPROACHES:
        raise UserError(f"hyperparameter 'approach' must be one of {', '.join(APPROACHES)}, got {get('approach')!r}; "
                        "fix the value")
    from bench.ctorl.approach import SHAPES

    for key in STOP_KEYS:
        if not (isinstance(get(key), (int, float)) and 0.0 < float(get(key)) < float("inf")):
            raise UserError(f"hyperparameter '{key}' must be a finite number > 0, got {get(key)}; fix the value")
    if get("stop_shape") not in SHAPES:
        raise UserError(f"hyperparameter 'stop_shape' must be one of {', '.join(SHAPES)}, got {get('stop_shape')!r}; "
                        "fix the value")
    for key in STOP_ONLY:
        if get("approach") != "stop" and key in hp and hp[key] != HYPERPARAMS[key][1]:
            raise UserError(f"hyperparameter '{key}' applies only with approach: stop (this run has approach: "
                            f"{get('approach')}); drop it or pass overrides approach=stop", settings=["overrides"])
    if get("clock") not in CLOCKS:
        raise UserError(f"hyperparameter 'clock' must be one of {', '.join(CLOCKS)}, got {get('clock')!r}; "
                        "fix the value")
    if version(hp) == "v2" and get("clock") != "time":
        raise UserError(f"hyperparameter 'clock={get('clock')}' is a v1 option; imitation v2 hands over at the "
                        "nearest phase and then runs in time: drop it or pass overrides imitation=v1",
                        settings=["overrides"])
    other = "v1" if version(hp) == "v2" else "v2"
    for key in _ONLY[other]:
        if key in hp and hp[key] != HYPERPARAMS[key][1]:
            raise UserError(f"hyperparameter '{key}' is an imitation {other} option (this run uses "
                            f"{version(hp)}); drop it or pass overrides imitation={other}", settings=["overrides"])
    if env_entry.family != "laikago":
        raise UserError(f"algorithm 'cto-rl' needs a Laikago task (LaikagoJumpUp-v0/v1, LaikagoHurdle-v0/v1), "
                        f"not '{env_entry.id}'; pick one of those envs")
    stage_indices(hp, load_for_env(hp, env_entry.id))


def wrap_env(env, hp: dict[str, Any], env_entry, training: bool):
    """The registry's ``env_wrapper``: the imitation wrapper of the version ``hp`` names around ``env``
    (v1 for hyperparameters without ``imitation``, i.e. every manifest written before v2)."""
    from bench.ctorl.imitation import CTOImitation
    from bench.ctorl.imitation_v2 import ImitationV2, params_v2
    from envs.laikago import LaikagoEnv

    validate(hp, env_entry)
    if not isinstance(env.unwrapped, LaikagoEnv):
        raise UserError(f"cto-rl needs a Laikago env, got {type(env.unwrapped).__name__}; pick a Laikago task")
    buf = load_for_env(hp, env_entry.id)
    if version(hp) == "v2":
        return ImitationV2(env, buf, params_v2(hp), training=training)
    return CTOImitation(env, buf, params_from(hp), training=training)
