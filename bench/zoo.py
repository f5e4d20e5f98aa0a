"""rl-zoo3 hyperparameter files read as they are (``--hyperparams hyperparams/ppo.yml``).

An rl-zoo3 file (DLR-RM/rl-baselines3-zoo, ``hyperparams/<algo>.yml``) maps Gymnasium ids (and
``default`` / ``atari``) to entries; each entry mixes the algorithm's constructor arguments with
zoo keys: ``n_timesteps`` (the budget), ``n_envs``, ``normalize`` (bool or a ``dict(...)``
string), ``policy_kwargs`` (a ``dict(...)`` string), ``lin_X`` schedules, ``noise_type`` /
``noise_std``, and wrappers the suite cannot build (``env_wrapper``, ``frame_stack``, ...).

:func:`zoo_layer` turns the env's entry into one layer of suite hyperparameters (validated by
:mod:`bench.config` like any other layer, which calls it: this module imports nothing of
``bench.config``, it is given the algorithm's keys), labelled with the file and the entry.
The zoo ``eval``-s its strings; here :func:`literal` reads them with :mod:`ast`: ``dict(...)``
calls with keyword arguments, lists, tuples, mappings, numbers, strings, booleans, ``None``, and
activation classes by name (``nn.ReLU``, ``th.nn.Tanh``, ``torch.nn.GELU``). Anything else
(other names, calls, arithmetic) is refused. Hand-written: rl-zoo3 has no safe reader (it calls
``eval``) and :func:`ast.literal_eval` reads no ``dict(...)`` call and no class name.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path
from typing import Any, Collection

import yaml

from bench.errors import UserError

__all__ = ["ZooClass", "literal", "is_zoo_mapping", "select_entry", "to_suite", "zoo_layer", "default_budget",
           "zoo_algo_name"]

ENV_ID = re.compile(r"^(?:[\w.\-]+[:/])?(?P<name>[\w.\-]+?)-v(?P<version>\d+)$")
SPECIAL_ENTRIES = ("default", "atari")
#: rl-zoo3 algorithm names (its ALGOS table) -> the suite's names, where they differ
ZOO_ALGO_NAMES = {"ppo_lstm": "ppo-lstm"}
#: zoo keys the suite honours with a suite key of its own (see :func:`to_suite`)
HANDLED = {"n_timesteps", "n_envs", "policy", "normalize", "policy_kwargs", "noise_type", "noise_std"}
#: zoo keys naming wrappers, callbacks or buffers the suite does not build: refused in one line
REFUSED = {
    "env_wrapper": "the suite wraps envs through its registry entry (a wrapper per algorithm), not per file",
    "frame_stack": "the suite stacks no frames (VecFrameStack); its envs are state-based",
    "vec_env_wrapper": "the suite builds its own vectorised envs (DummyVecEnv + VecNormalize)",
    "callback": "the suite composes its own callbacks (evaluation, checkpoints)",
    "env_kwargs": "the suite's env kwargs live in the registry entry (train_env_kwargs: training envs only)",
    "eval_env_kwargs": "the suite's evaluation env is the registry entry's",
    "monitor_kwargs": "the suite's Monitor records the registry entry's info_keywords",
    "replay_buffer_class": "the suite's replay buffers are the algorithm's own (checkpointed by bench.replay)",
    "replay_buffer_kwargs": "the suite's replay buffers are the algorithm's own (checkpointed by bench.replay)",
    "normalize_kwargs": "the suite's VecNormalize takes normalize and norm_reward only",
}
#: policy_kwargs the suite has its own keys for; the rest (plain values) go to policy_kwargs_extra
POLICY_KEYS = ("net_arch", "activation_fn", "log_std_init", "ortho_init")
#: zoo keys whose ``lin_X`` value is a linear schedule -> the suite key that turns it on
SCHEDULE_KEYS = {"learning_rate": "learning_rate_schedule", "clip_range": "clip_range_schedule"}


class ZooClass(str):
    """A class named in a zoo string (e.g. ``th.optim.RMSprop``) that is not an activation: kept
    as its dotted name so :func:`to_suite` can refuse it by name."""


# ------------------------------------------------------------------------------ literal
def literal(text: str, where: str = "policy_kwargs") -> Any:
    """The Python value of a zoo string such as ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``,
    read without ``eval``; activation names become the ``torch.nn`` classes."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise UserError(f"{where} {text!r} is not a Python literal; write e.g. \"dict(net_arch=[64, 64])\"") from None
    return _value(tree.body, text, where)


def _value(node: ast.AST, text: str, where: str) -> Any:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool, type(None))):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        inner = _value(node.operand, text, where)
        if isinstance(inner, (int, float)) and not isinstance(inner, bool):
            return -inner if isinstance(node.op, ast.USub) else inner
    elif isinstance(node, (ast.List, ast.Tuple)):
        items = [_value(e, text, where) for e in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    elif isinstance(node, ast.Dict) and all(k is not None for k in node.keys):
        return {_value(k, text, where): _value(v, text, where) for k, v in zip(node.keys, node.values)}
    elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict"
          and not node.args and all(k.arg for k in node.keywords)):
        return {k.arg: _value(k.value, text, where) for k in node.keywords}
    elif isinstance(node, (ast.Name, ast.Attribute)):
        return _class(_dotted(node), text, where)
    raise UserError(f"{where} {text!r}: '{ast.unparse(node)}' is not a literal the suite reads (numbers, "
                    f"strings, booleans, lists, dict(...), activation names such as nn.ReLU); rewrite it")


def _dotted(node: ast.AST) -> str:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
    return ".".join(reversed(parts))


def _class(name: str, text: str, where: str) -> Any:
    """``nn.ReLU`` / ``th.nn.ReLU`` / ``torch.nn.ReLU`` -> the class; other names -> :class:`ZooClass`."""
    head, _, cls_name = name.rpartition(".")
    if head in ("nn", "th.nn", "torch.nn"):
        import torch.nn as nn
        from torch.nn.modules import activation

        cls = getattr(activation, cls_name, None)
        if isinstance(cls, type) and issubclass(cls, nn.Module):
            return cls
        raise UserError(f"{where} {text!r}: '{name}' is not a torch activation class; use e.g. nn.ReLU or nn.Tanh")
    return ZooClass(name)


# ------------------------------------------------------------------------------- entries
def is_zoo_mapping(data: Any) -> bool:
    """True for an rl-zoo3 file: a mapping whose keys include Gymnasium ids (or ``default`` /
    ``atari``) with mappings as values.  Suite files have hyperparameter names as keys."""
    return isinstance(data, dict) and any(
        isinstance(k, str) and isinstance(v, dict) and (k in SPECIAL_ENTRIES or ENV_ID.match(k))
        for k, v in data.items())


def select_entry(data: dict[str, Any], env: str, path: Path) -> tuple[str, dict[str, Any], str]:
    """The entry of ``env`` in the zoo mapping ``data``: ``(entry name, entry, note)``.

    As rl-zoo3 picks it (the exact id, else ``default``), with one addition: when the file has no
    entry for this id but exactly one for another version of the same env (the zoo's Hopper-v4
    for the suite's Hopper-v5), that entry is taken before ``default``.  ``note`` says why the
    entry is not the exact id (empty when it is)."""
    if isinstance(data.get(env), dict):
        return env, data[env], ""
    m = ENV_ID.match(env)
    if m:
        same = sorted((k for k in data if isinstance(k, str) and isinstance(data[k], dict)
                       and (k2 := ENV_ID.match(k)) and k2["name"] == m["name"]),
                      key=lambda k: int(ENV_ID.match(k)["version"]))
        if same:
            return same[-1], data[same[-1]], f"no {env} entry; took the {same[-1]} entry (same env, another version)"
    if isinstance(data.get("default"), dict):
        return "default", data["default"], f"no {env} entry; took the file's 'default' entry, as rl-zoo3 does"
    ids = sorted(k for k in data if isinstance(k, str) and isinstance(data[k], dict))
    raise UserError(f"rl-zoo3 file '{path}' has no entry for {env} (nor another version of it, nor 'default'); "
                    f"it has {', '.join(ids[:12])}{' ...' if len(ids) > 12 else ''}: pick another env or file",
                    settings=["env"])


def to_suite(entry: dict[str, Any], algo: str, where: str, schema: Collection[str],
             activations: dict[str, str]) -> dict[str, Any]:
    """A zoo entry as suite hyperparameters (``n_timesteps`` left out: see :func:`default_budget`).
    ``schema``: the algorithm's hyperparameter keys (:func:`bench.config.algo_schema`);
    ``activations``: suite name -> torch class name (:data:`bench.config.ACTIVATIONS`). Keys that are
    neither constructor arguments nor zoo keys the suite honours are refused with one line naming
    the key and ``where``."""
    out: dict[str, Any] = {}
    for key, value in entry.items():
        if key in REFUSED:
            raise UserError(f"rl-zoo3 key '{key}' ({where}) cannot be honoured: {REFUSED[key]}; "
                            f"remove it from a copy of the entry")
        if key == "n_timesteps":
            continue
        if key == "normalize":
            out.update(_normalize(value, where))
        elif key == "policy_kwargs":
            kwargs = literal(value, f"policy_kwargs ({where})") if isinstance(value, str) else value
            out.update(_policy_kwargs(kwargs, where, activations))
        elif isinstance(value, str) and value.startswith("lin_"):
            if key not in SCHEDULE_KEYS or SCHEDULE_KEYS[key] not in schema:
                raise UserError(f"rl-zoo3 schedule '{key}: {value}' ({where}) cannot be honoured: the suite has "
                                f"linear schedules for {', '.join(k for k in SCHEDULE_KEYS if k in schema)} only")
            out[key] = _schedule_start(key, value, where)
            out[SCHEDULE_KEYS[key]] = "linear"
        elif key in HANDLED or key in schema:
            out[key] = value
        else:
            raise UserError(f"unknown key '{key}' in rl-zoo3 {where}: neither a {algo} constructor argument nor "
                            f"a zoo key the suite reads ({', '.join(sorted(HANDLED))}); remove or rename it")
    return out


def _schedule_start(key: str, value: str, where: str) -> float:
    try:
        return float(value[len("lin_"):])
    except ValueError:
        raise UserError(f"rl-zoo3 schedule '{key}: {value}' ({where}) must be lin_<number>, e.g. lin_0.0003") from None


def _normalize(value: Any, where: str) -> dict[str, Any]:
    """``normalize: true`` or ``"dict(norm_obs=True, norm_reward=False)"`` -> normalize, norm_reward."""
    if isinstance(value, str):
        value = literal(value, f"normalize ({where})")
    if isinstance(value, bool):
        return {"normalize": value}
    if not isinstance(value, dict):
        raise UserError(f"rl-zoo3 normalize ({where}) must be true, false or dict(norm_obs=..., norm_reward=...), "
                        f"got {value!r}")
    extra = sorted(set(value) - {"norm_obs", "norm_reward"})
    if extra:
        raise UserError(f"rl-zoo3 normalize ({where}) sets {extra[0]}: the suite's VecNormalize takes norm_obs and "
                        f"norm_reward only; remove it from a copy of the entry")
    obs, reward = bool(value.get("norm_obs", True)), bool(value.get("norm_reward", True))
    if not obs and reward:
        raise UserError(f"rl-zoo3 normalize ({where}) normalises rewards without observations: the suite's "
                        f"normalize always normalises observations; use a copy with norm_obs=True or no normalize")
    return {"normalize": obs, **({"norm_reward": reward} if obs else {})}


def _policy_kwargs(kwargs: Any, where: str, activations: dict[str, str]) -> dict[str, Any]:
    if not isinstance(kwargs, dict):
        raise UserError(f"rl-zoo3 policy_kwargs ({where}) must be dict(...), got {kwargs!r}")
    out: dict[str, Any] = {}
    extra: dict[str, Any] = {}
    names = {cls: name for name, cls in activations.items()}
    for key, value in kwargs.items():
        bad = _find_class(value)
        if key == "activation_fn" and isinstance(value, type):
            if value.__name__ not in names:
                raise UserError(f"rl-zoo3 policy_kwargs ({where}): activation nn.{value.__name__} is not one the suite "
                                f"builds ({', '.join('nn.' + c for c in names)})")
            out["activation_fn"] = names[value.__name__]
        elif bad is not None:
            raise UserError(f"rl-zoo3 policy_kwargs ({where}): {key}={bad} cannot be honoured: the suite maps activation "
                            f"names only (nn.ReLU, nn.Tanh, ...), not other classes; remove it from a copy of the entry")
        elif key in POLICY_KEYS:
            out[key] = value
        else:
            extra[key] = value
    if extra:
        out["policy_kwargs_extra"] = extra
    return out


def _find_class(value: Any) -> str | None:
    """The first class name inside ``value`` (activation classes outside activation_fn too)."""
    if isinstance(value, ZooClass):
        return str(value)
    if isinstance(value, type):
        return f"nn.{value.__name__}"
    items = value.values() if isinstance(value, dict) else value if isinstance(value, (list, tuple)) else ()
    return next((c for c in map(_find_class, items) if c is not None), None)


# ----------------------------------------------------------------------------- the file
def _load(path: Path) -> Any:
    try:
        return yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None  # read_hyperparams_file gives the one-line error for such a file


def zoo_algo_name(stem: str) -> str:
    return ZOO_ALGO_NAMES.get(stem, stem)


def zoo_layer(path: Path, algo: str, env: str, schema: Collection[str],
              activations: dict[str, str]) -> tuple[str, dict[str, Any]] | None:
    """One layer for :func:`bench.config.resolve_with_sources`: ``(label, hyperparameters)`` of an
    rl-zoo3 file's entry for ``env``, labelled ``<file> entry <id> (rl-zoo3)``; None for any other
    file (a suite file or a ``bench tune`` best file, which the caller reads)."""
    from bench.registry import ALGOS

    data = _load(path)
    if not is_zoo_mapping(data):
        return None
    stem = zoo_algo_name(Path(path).stem)
    if stem in ALGOS and stem != algo:
        raise UserError(f"'{path}' is rl-zoo3's file for {stem}, not {algo}; pass algo {stem} or {algo}'s file",
                        settings=["algo"])
    from bench.paths import shown_path

    name, entry, note = select_entry(data, env, Path(path))
    where = f"{shown_path(path)} entry {name} (rl-zoo3)"  # recorded in the manifest: never absolute
    _note(f"note: {path}: {note}" if note else "")
    return where, to_suite(entry, algo, where, schema, activations)


_NOTED: set[str] = set()


def _note(line: str) -> None:
    """Print ``line`` to stderr once per process (the file is resolved more than once per run)."""
    if line and line not in _NOTED:
        _NOTED.add(line)
        print(line, file=sys.stderr)


def default_budget(path: Path | None, env: str) -> int:
    """``n_timesteps`` of ``env``'s entry in the rl-zoo3 file ``path``: the budget when
    ``--timesteps`` is not given."""
    data = _load(path) if path is not None and Path(path).is_file() else None
    if is_zoo_mapping(data):
        name, entry, _why = select_entry(data, env, Path(path))
        steps = entry.get("n_timesteps")
        if isinstance(steps, (int, float)) and not isinstance(steps, bool) and steps >= 1:
            _note(f"note: budget {int(steps)} steps: n_timesteps of {path} entry {name}")
            return int(steps)
        raise UserError(f"{path} entry {name} has no n_timesteps; pass timesteps", settings=["timesteps"])
    raise UserError("timesteps is required (it may be left out only with hyperparams_file naming an rl-zoo3 file "
                    "whose entry has n_timesteps); pass e.g. timesteps 100000",
                    settings=["timesteps", "hyperparams_file"])
