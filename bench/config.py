"""Run configuration: the typed :class:`RunSpec` and hyperparameters as data.

Hyperparameters are flat mappings.  Valid keys for an algorithm are its class's
constructor arguments (read from the signature, so a new algorithm needs no
list here) plus the suite keys in :data:`SUITE_KEYS`, which the suite turns into
wrappers, ``policy_kwargs`` or schedules.  Values are plain YAML scalars, lists
and mappings; nothing is ever ``eval``-ed.

Resolution order (later wins): class defaults <- preset ``algos.<algo>`` <-
preset ``envs.<env>.<algo>`` <- ``--hyperparams FILE`` <- ``--set key=value``.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from bench.errors import UserError

PRESET_DIR = Path(__file__).parent / "hyperparams"
DEFAULT_PRESET = "tuned"

# Suite keys: name -> (accepted types, default, help).  None in types = "may be null".
SUITE_KEYS: dict[str, tuple[tuple, Any, str]] = {
    "policy": ((str,), "MlpPolicy", "SB3 policy name"),
    "n_envs": ((int,), 1, "parallel training envs (DummyVecEnv)"),
    "normalize": ((bool,), False, "VecNormalize observations (and rewards, see norm_reward)"),
    "norm_reward": ((bool,), True, "with normalize: also normalise returns"),
    "net_arch": ((list, dict), None, "hidden layers, e.g. [64, 64] or {pi: [64, 64], vf: [64, 64]}"),
    "activation_fn": ((str,), None, "tanh | relu | elu | leaky_relu | gelu"),
    "log_std_init": ((float,), None, "initial log std of Gaussian policies"),
    "ortho_init": ((bool,), None, "orthogonal initialisation (on-policy)"),
    "learning_rate_schedule": ((str,), "constant", "constant | linear (to 0 over the budget)"),
    "noise_type": ((str,), "none", "off-policy action noise: none | normal | ornstein-uhlenbeck"),
    "noise_std": ((float,), 0.1, "action-noise standard deviation (fraction of the action range)"),
    "clip_range_schedule": ((str,), None, "constant | linear (to 0 over the budget; rl-zoo3's lin_ clip_range); "
                            "null: constant"),
    "policy_kwargs_extra": ((dict,), None, "further policy_kwargs of plain values (e.g. TQC's n_quantiles, "
                            "from rl-zoo3 files)"),
    "train_env_kwargs": ((dict,), None, "env constructor kwargs for the training envs only (training aids, "
                         "e.g. {success_bonus: 10}); evaluation envs never get them"),
}

@dataclass(frozen=True)
class Range:
    """A valid numeric range ``low .. high``; ``*_open`` excludes the end point."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = True

    def __contains__(self, v: float) -> bool:
        lo_ok = v > self.low if self.low_open else v >= self.low
        hi_ok = v < self.high if self.high_open else v <= self.high
        return bool(lo_ok and hi_ok)

    def __str__(self) -> str:
        return f"{'(' if self.low_open else '['}{_num(self.low)}, {_num(self.high)}{')' if self.high_open else ']'}"


def _num(v: float) -> str:
    return "inf" if v == math.inf else "-inf" if v == -math.inf else f"{v:g}"


_POSITIVE = Range(0.0, low_open=True)
_AT_LEAST_0 = Range(0.0)
_AT_LEAST_1 = Range(1)
_UNIT = Range(0.0, 1.0, high_open=False)
_UNIT_OPEN_LOW = Range(0.0, 1.0, low_open=True, high_open=False)

# Valid ranges of numeric hyperparameters (any algorithm that has the key).  A value
# of another type (SAC's ent_coef "auto", train_freq [1, "episode"], null) is left
# to the type check; every float must also be finite.
RANGES: dict[str, Range] = {
    "n_envs": _AT_LEAST_1, "n_steps": _AT_LEAST_1, "batch_size": _AT_LEAST_1, "n_epochs": _AT_LEAST_1,
    "buffer_size": _AT_LEAST_1, "learning_starts": Range(0), "train_freq": _AT_LEAST_1,
    "gradient_steps": Range(-1), "policy_delay": _AT_LEAST_1, "target_update_interval": _AT_LEAST_1,
    "vf_iters": _AT_LEAST_1, "cg_max_steps": _AT_LEAST_1, "n_critic_updates": _AT_LEAST_1,
    "line_search_max_iter": _AT_LEAST_1, "stats_window_size": _AT_LEAST_1,
    "learning_rate": _POSITIVE, "vf_learning_rate": _POSITIVE, "clip_range": _POSITIVE,
    "clip_range_vf": _POSITIVE, "max_grad_norm": _POSITIVE, "target_kl": _POSITIVE,
    "rms_prop_eps": _POSITIVE, "cg_damping": _AT_LEAST_0,
    "gamma": _UNIT, "gae_lambda": _UNIT, "tau": _UNIT_OPEN_LOW,
    "line_search_shrinking_factor": Range(0.0, 1.0, low_open=True, high_open=True),
    "ent_coef": _AT_LEAST_0, "vf_coef": _AT_LEAST_0, "noise_std": _AT_LEAST_0,
    "target_policy_noise": _AT_LEAST_0, "target_noise_clip": _AT_LEAST_0, "sde_sample_freq": Range(-1),
    "top_quantiles_to_drop_per_net": Range(0),
}


#: Upper bounds of the command line's budgets and counts, by option (argparse dest) name: past
#: them no machine finishes (10**12 steps are about three years at 10 000 steps/s), so such a
#: value is a typo. bench.cli checks every parsed option of these names before a command runs.
MAX_STEPS = 10**12
MAX_EPISODES = 10**7
BUDGET_LIMITS: dict[str, int] = {
    "timesteps": MAX_STEPS, "final_timesteps": MAX_STEPS, "scaling_steps": MAX_STEPS,
    "eval_freq": MAX_STEPS, "checkpoint_freq": MAX_STEPS,
    "episodes": MAX_EPISODES, "eval_episodes": MAX_EPISODES, "test_episodes": MAX_EPISODES,
    "trials": 10**6, "repeats": 10**4, "iterations": 10**7, "reps": 10**8, "fast_reps": 10**8,
}


def check_budget(name: str, value: Any) -> None:
    """UserError when an integer option ``name`` exceeds :data:`BUDGET_LIMITS`."""
    limit = BUDGET_LIMITS.get(name)
    if limit is not None and isinstance(value, int) and not isinstance(value, bool) and value > limit:
        flag = "--" + name.replace("_", "-")
        raise UserError(f"{flag} {value} is past any machine's budget (at most {limit:,}); "
                        f"pass a smaller {flag}")


def check_range(key: str, value: Any, where: str) -> None:
    """Raise UserError when a numeric ``value`` of ``key`` is not finite or outside :data:`RANGES`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    if isinstance(value, float) and not math.isfinite(value):
        raise UserError(f"hyperparameter '{key}' ({where}) = {value} is not a finite number; "
                        f"use a value in {RANGES.get(key, Range())}")
    if key in RANGES and value not in RANGES[key]:
        raise UserError(f"hyperparameter '{key}' ({where}) = {value} is out of range; "
                        f"use a value in {RANGES[key]}")


_ON_POLICY_ONLY = {"ortho_init"}
_OFF_POLICY_ONLY = {"noise_type", "noise_std"}

ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU", "gelu": "GELU"}

# Constructor arguments the suite sets itself (never from hyperparameter files).
_RESERVED = {
    "self", "policy", "env", "tensorboard_log", "policy_kwargs", "verbose", "seed", "device",
    "_init_setup_model", "replay_buffer_class", "replay_buffer_kwargs", "rollout_buffer_class",
    "rollout_buffer_kwargs", "action_noise", "monitor_wrapper", "supported_action_spaces",
}

# Types that cannot be read off a default value.
_TYPE_OVERRIDES: dict[str, tuple] = {
    "ent_coef": (float, str),          # SAC: "auto" or "auto_0.1"
    "target_entropy": (float, str),
    "target_kl": (float, type(None)),
    "clip_range_vf": (float, type(None)),
    "train_freq": (int, list),
    "learning_rate": (float,),
    "clip_range": (float,),
    "vf_learning_rate": (float,),
    "max_grad_norm": (float,),
}


@dataclass
class RunSpec:
    """Everything that defines one training run (one env, one algo, one seed)."""

    env: str
    """Environment id (suite entry or any registered Gymnasium id)."""
    algo: str
    """Algorithm name (see ``bench list``)."""
    seed: int = 0
    """Seed for the training env, the networks and the evaluation env (seed + 10000)."""
    timesteps: int = 100_000
    """Training budget in environment steps."""
    preset: str = DEFAULT_PRESET
    """Hyperparameter preset (a YAML file in bench/hyperparams)."""
    hyperparams_file: Path | None = None
    """YAML file of hyperparameters overriding the preset."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """Hyperparameters overriding everything (``--set``)."""
    out: Path = field(default_factory=lambda: default_results())
    """Root folder; the run goes to <out>/<env>/<algo>/seed<k> (default: ``bench.io.output_root()/results``)."""
    eval_freq: int | None = None
    """Steps between evaluations (default: the env entry's; 0 disables)."""
    eval_episodes: int | None = None
    """Episodes per evaluation (default: the env entry's)."""
    checkpoint_freq: int | None = None
    """Steps between checkpoints (default: eval_freq, or 50000 when eval is off; 0: no step trigger)."""
    checkpoint_minutes: float = 5.0
    """Also checkpoint this often on the wall clock (0: no clock trigger), so an early kill is resumable."""
    tensorboard: bool = False
    """Let SB3's logger write TensorBoard event files into <run>/tensorboard."""
    resume: bool = False
    """Continue an interrupted run, or extend a finished one to a larger budget."""
    force: bool = False
    """Delete an existing run folder and start again."""
    progress: bool = True
    """Show a progress bar."""
    torch_threads: int = 1
    """torch intra-op threads for this run."""
    track: str | None = None
    """Experiment tracker (``mlflow``: params, tags, evaluations, manifest; see bench.track), or None."""
    tracking_uri: str | None = None
    """The tracker's store (default: an SQLite store in ``bench.io.output_root()/mlruns``)."""

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["out"] = str(self.out)
        d["hyperparams_file"] = str(self.hyperparams_file) if self.hyperparams_file else None
        return d


def default_results() -> Path:
    """Where ``bench train`` puts run folders unless told: ``<output_root>/results``."""
    from bench.io import output_root

    return output_root() / "results"


# ---------------------------------------------------------------------------- presets
def available_presets() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


@lru_cache(maxsize=None)
def load_preset(name: str) -> dict[str, Any]:
    path = PRESET_DIR / f"{name}.yaml"
    if not path.is_file():
        close = difflib.get_close_matches(name, available_presets(), n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise UserError(f"unknown preset '{name}': {hint}choose one of {', '.join(available_presets())}")
    data = yaml.safe_load(path.read_text()) or {}
    return data


def preset_layers(preset: str, algo: str, env: str) -> list[tuple[str, dict[str, Any]]]:
    """The preset's layers that apply to (algo, env), each with a label for errors."""
    data = load_preset(preset)
    if data.get("every_algorithm"):  # e.g. sb3: class defaults for any registered algorithm
        return [(f"{preset}.yaml (class defaults)", {})]
    layers = []
    if algo in (data.get("algos") or {}):
        layers.append((f"{preset}.yaml algos.{algo}", data["algos"][algo] or {}))
    env_block = (data.get("envs") or {}).get(env) or {}
    if algo in env_block:
        layers.append((f"{preset}.yaml envs.{env}.{algo}", env_block[algo] or {}))
    if not layers and preset != DEFAULT_PRESET:
        covered = sorted(f"{a}/{e}" for e, block in (data.get("envs") or {}).items() for a in block)
        raise UserError(
            f"preset '{preset}' has no hyperparameters for algo '{algo}' on '{env}' "
            f"(it covers {', '.join(covered) or 'nothing'}); use --preset {DEFAULT_PRESET} or another preset"
        )
    return layers


# ------------------------------------------------------------------------- validation
@lru_cache(maxsize=None)
def algo_schema(algo: str) -> dict[str, tuple[tuple, Any]]:
    """Valid hyperparameter keys for ``algo``: key -> (accepted types, default)."""
    from bench.registry import get_algo

    cls = get_algo(algo).load_class()
    schema: dict[str, tuple[tuple, Any]] = {}
    for name, param in inspect.signature(cls.__init__).parameters.items():
        if name in _RESERVED or param.kind in (param.VAR_KEYWORD, param.VAR_POSITIONAL):
            continue
        default = param.default if param.default is not inspect.Parameter.empty else None
        if name in _TYPE_OVERRIDES:
            types = _TYPE_OVERRIDES[name]
        elif isinstance(default, bool):
            types = (bool,)
        elif isinstance(default, int):
            types = (int,)
        elif isinstance(default, float):
            types = (float,)
        elif isinstance(default, str):
            types = (str,)
        elif isinstance(default, tuple):
            types = (list,)
        else:
            types = (float, int, str, bool, list, dict, type(None))
        schema[name] = (types, default)
    entry = get_algo(algo)
    kind = entry.kind
    for name, (types, default, _help) in {**SUITE_KEYS, **entry.extra_schema()}.items():
        if name in _ON_POLICY_ONLY and kind != "on_policy":
            continue
        if name in _OFF_POLICY_ONLY and kind != "off_policy":
            continue
        if name == "clip_range_schedule" and "clip_range" not in schema:
            continue
        default = entry.policy if name == "policy" else default  # recurrent PPO: MlpLstmPolicy
        schema[name] = (types + ((type(None),) if default is None else ()), default)
    return schema


def _type_names(types: tuple) -> str:
    return " or ".join("null" if t is type(None) else t.__name__ for t in types)


def coerce_value(key: str, value: Any, types: tuple, where: str) -> Any:
    """Check ``value`` against ``types``; convert int->float and numeric strings."""
    if isinstance(value, str) and (float in types or int in types) and str not in types:
        try:
            parsed = yaml.safe_load(value) if not value.strip().lower().startswith(("nan", "inf")) else value
            if isinstance(parsed, str):
                parsed = float(parsed)
            value = parsed
        except (ValueError, yaml.YAMLError):
            pass
    if isinstance(value, bool):
        if bool in types:
            return value
    elif isinstance(value, int) and int in types:
        return value
    elif isinstance(value, (int, float)) and float in types:
        return float(value)
    elif isinstance(value, tuple) and list in types:
        return list(value)
    elif isinstance(value, str) and float in types and str in types:
        try:
            return float(value)
        except ValueError:
            return value
    elif any(isinstance(value, t) for t in types if t not in (int, float, bool)):
        return value
    raise UserError(
        f"hyperparameter '{key}' ({where}) must be {_type_names(types)}, got {value!r} "
        f"({type(value).__name__}); fix the value"
    )


def validate(algo: str, params: dict[str, Any], where: str) -> dict[str, Any]:
    schema = algo_schema(algo)
    out = {}
    for key, value in params.items():
        if key not in schema:
            close = difflib.get_close_matches(key, list(schema), n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise UserError(
                f"unknown hyperparameter '{key}' for {algo} ({where}): {hint}"
                f"valid keys are {', '.join(sorted(schema))}"
            )
        out[key] = coerce_value(key, value, schema[key][0], where)
        check_range(key, out[key], where)
    if "activation_fn" in out and out["activation_fn"] is not None and out["activation_fn"] not in ACTIVATIONS:
        raise UserError(f"hyperparameter 'activation_fn' ({where}) must be one of {', '.join(ACTIVATIONS)}, "
                        f"got {out['activation_fn']!r}")
    if out.get("learning_rate_schedule", "constant") not in ("constant", "linear"):
        raise UserError(f"hyperparameter 'learning_rate_schedule' ({where}) must be constant or linear")
    if out.get("clip_range_schedule") not in (None, "constant", "linear"):
        raise UserError(f"hyperparameter 'clip_range_schedule' ({where}) must be constant or linear")
    if out.get("noise_type", "none") not in ("none", "normal", "ornstein-uhlenbeck"):
        raise UserError(f"hyperparameter 'noise_type' ({where}) must be none, normal or ornstein-uhlenbeck")
    return out


def parse_set(items: list[str] | None) -> dict[str, Any]:
    """Parse repeated ``--set key=value`` (values are YAML scalars/lists/maps)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise UserError(f"--set expects key=value, got '{item}' (e.g. --set learning_rate=3e-4)")
        try:
            value = yaml.safe_load(raw) if raw.strip() else None
        except yaml.YAMLError:
            value = raw
        out[key.strip()] = value
    return out


def read_hyperparams_file(path: Path) -> dict[str, Any]:
    """A YAML mapping of hyperparameters; ``bench tune``'s best file (with a
    top-level ``hyperparams`` mapping and metadata beside it) is accepted as is."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"hyperparameter file '{path}' does not exist; pass an existing YAML file")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise UserError(f"hyperparameter file '{path}' is not a text (UTF-8 YAML) file; pass a YAML file") from None
    except yaml.YAMLError as exc:
        raise UserError(f"hyperparameter file '{path}' is not valid YAML ({str(exc).splitlines()[0]})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise UserError(f"hyperparameter file '{path}' must hold a mapping of key: value")
    if isinstance(data.get("hyperparams"), dict):
        data = data["hyperparams"]
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise UserError(f"hyperparameter file '{path}' has a key {bad[0]!r} that is not a name; "
                        f"keys must be hyperparameter names such as learning_rate")
    return data


def resolve_hyperparams(
    algo: str,
    env: str,
    preset: str = DEFAULT_PRESET,
    hyperparams_file: Path | None = None,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The fully resolved, validated hyperparameters (suite keys filled in)."""
    full = {k: v for k, (v, _where) in resolve_with_sources(algo, env, preset, hyperparams_file, overrides).items()}
    from bench.registry import get_algo, get_env

    if get_algo(algo).validator:  # range checks the types cannot express (e.g. CTO-RL's buffer)
        get_algo(algo).validate(full, get_env(env))
    if full.get("train_env_kwargs"):
        get_env(env).check_train_kwargs(full["train_env_kwargs"])
    return full


def resolve_with_sources(
    algo: str,
    env: str,
    preset: str = DEFAULT_PRESET,
    hyperparams_file: Path | None = None,
    overrides: dict[str, Any] | None = None,
) -> dict[str, tuple[Any, str]]:
    """The validated values of :func:`resolve_hyperparams` (without the algorithm's
    own validator), each with the layer it came from: ``class default``, ``suite
    default``, ``tuned.yaml envs.Hopper-v5.ppo``, the file, or ``--set``."""
    from bench.registry import get_algo

    wrapper_keys = get_algo(algo).extra_schema()

    def default_source(key: str) -> str:
        if key in wrapper_keys:
            return f"{algo} wrapper default"
        return "suite default" if key in SUITE_KEYS else "class default"

    full = {k: (v, default_source(k)) for k, (_t, v) in sorted(algo_schema(algo).items())}
    layers = [(where, dict(layer)) for where, layer in preset_layers(preset, algo, env)]
    if hyperparams_file:
        from bench.zoo import file_layer  # a suite file, a `bench tune` best file or an rl-zoo3 file

        layers.append(file_layer(hyperparams_file, algo, env))
    if overrides:
        layers.append(("--set", overrides))
    for where, layer in layers:
        full.update({k: (v, where) for k, v in validate(algo, layer, where).items()})
    return full


# ------------------------------------------------------------------- building models
def model_kwargs(algo: str, hp: dict[str, Any], action_dim: int | None = None) -> dict[str, Any]:
    """Turn resolved hyperparameters into constructor kwargs for the algo class."""
    import torch.nn as nn

    from bench.registry import get_algo

    wrapper_keys = get_algo(algo).extra_schema()
    kwargs = {k: v for k, v in hp.items() if k not in SUITE_KEYS and k not in wrapper_keys}
    schema = algo_schema(algo)
    # keep only what differs from the class default, so SB3 sees plain arguments
    kwargs = {k: v for k, v in kwargs.items() if v != schema[k][1] or k in ("learning_rate",)}
    if "train_freq" in kwargs and isinstance(kwargs["train_freq"], list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    policy_kwargs: dict[str, Any] = {}
    if hp.get("net_arch") is not None:
        policy_kwargs["net_arch"] = hp["net_arch"]
    if hp.get("activation_fn") is not None:
        policy_kwargs["activation_fn"] = getattr(nn, ACTIVATIONS[hp["activation_fn"]])
    if hp.get("log_std_init") is not None:
        policy_kwargs["log_std_init"] = hp["log_std_init"]
    if hp.get("ortho_init") is not None:
        policy_kwargs["ortho_init"] = hp["ortho_init"]
    policy_kwargs.update(hp.get("policy_kwargs_extra") or {})
    if policy_kwargs:
        kwargs["policy_kwargs"] = policy_kwargs
    if hp.get("learning_rate_schedule") == "linear":
        lr0 = float(hp["learning_rate"])
        kwargs["learning_rate"] = LinearSchedule(lr0)
    if hp.get("clip_range_schedule") == "linear":  # SB3's own class: no suite import to unpickle it
        from stable_baselines3.common.utils import LinearSchedule as SB3Linear

        kwargs["clip_range"] = SB3Linear(float(hp["clip_range"]), 0.0, 1.0)
    if hp.get("noise_type", "none") not in ("none", None) and action_dim:
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        cls = NormalActionNoise if hp["noise_type"] == "normal" else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = cls(mean=np.zeros(action_dim), sigma=hp["noise_std"] * np.ones(action_dim))
    return kwargs


class LinearSchedule:
    """``lr(progress_remaining) = lr0 * progress_remaining`` (picklable, unlike a lambda)."""

    def __init__(self, initial: float):
        self.initial = initial

    def __call__(self, progress_remaining: float) -> float:
        return self.initial * progress_remaining

    def __repr__(self) -> str:
        return f"LinearSchedule({self.initial})"
