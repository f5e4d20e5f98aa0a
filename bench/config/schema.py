"""Hyperparameter keys, types and resolution: an algorithm's schema read from its class signature
plus the suite keys (:data:`SUITE_KEYS`), coercion and validation of values, ``--set`` and
``--hyperparams`` parsing, and the resolution of preset layers, file and overrides
(:func:`resolve_hyperparams`, :func:`resolve_with_sources`)."""

from __future__ import annotations

import difflib
import inspect
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from bench.config.presets import DEFAULT_PRESET, preset_layers
from bench.config.ranges import check_range
from bench.errors import UserError
from bench.paths import shown_path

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
            raise UserError(f"overrides expects key=value, got '{item}' (e.g. overrides learning_rate=3e-4)",
                            settings=["overrides"])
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
        from bench.zoo import zoo_layer  # an rl-zoo3 file (per-env entries): its entry for env

        zoo = zoo_layer(hyperparams_file, algo, env, algo_schema(algo), ACTIVATIONS)
        layers.append(zoo or (shown_path(hyperparams_file), read_hyperparams_file(hyperparams_file)))
    if overrides:
        layers.append(("--set", overrides))
    for where, layer in layers:
        full.update({k: (v, where) for k, v in validate(algo, layer, where).items()})
    return full
