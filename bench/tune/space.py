"""Search spaces as data: one YAML file per search space in the ``studies`` package.

A space file looks like::

    algo: ppo
    fixed: {n_envs: 1}                # passed to every trial as is
    space:
      learning_rate: {type: float, low: 1.0e-5, high: 3.0e-3, log: true}
      gamma:         {type: float, low: 0.9, high: 0.9999}
      batch_size:    {type: categorical, choices: [32, 64, 128], at_most: n_steps * n_envs}
      net_arch:      {type: categorical, choices: [[64, 64], [256, 256]]}

``--space FILE|NAME`` layers a user file (or a packaged space by name, e.g. ``paper-tpe_ppo``:
paper 001's space for PPO, whose old name ``seed001_ppo`` still works, :func:`packaged_name`)
over the algorithm's default space
(``studies/<space>.yaml``, ``<space>`` being the registry entry's ``space_name``;
the files are package data of the top-level ``studies`` package, so a
non-editable install has them too): its ``space`` entries replace or add parameters, an
entry set to ``null`` removes one, its ``fixed`` entries are merged, and
``replace: true`` drops the default space altogether.  Nothing is ``eval``-ed:
``at_most`` is a product of hyperparameter names and integers.

``at_most`` handles conditional constraints without changing the distribution
TPE sees: the sampled value is kept as the Optuna parameter, and the value the
trial trains with is clipped to the bound (recorded in the trial's user
attribute ``hyperparams``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from bench.errors import UserError

TYPES = ("float", "int", "categorical")


def space_resource(space_name: str):
    """The packaged search space ``studies/<space_name>.yaml`` (an importlib Traversable)."""
    from importlib.resources import files

    return files("studies").joinpath(f"{space_name}.yaml")


def packaged_name(name: str) -> str:
    """A packaged space's file name (stem) for ``name``.  Spaces made for a preset are named
    ``<preset>_<algo>`` (``paper-tpe_ppo``: paper 001's PPO space over preset paper-tpe), so a
    preset's old name (``bench.config.presets.ALIASES``) is that of its spaces too: ``seed001_ppo`` is
    ``paper-tpe_ppo``.  Any other name comes back as it is."""
    from bench.config import PRESET_ALIASES

    prefix, sep, rest = name.partition("_")
    return f"{PRESET_ALIASES[prefix]}_{rest}" if sep and prefix in PRESET_ALIASES else name


def space_aliases() -> dict[str, str]:
    """The old names of the packaged spaces -> their names now (``bench list --spaces``)."""
    from bench.config import PRESET_ALIASES

    return {f"{old}_{name.partition('_')[2]}": name for old, new in PRESET_ALIASES.items()
            for name in packaged_spaces() if name.startswith(f"{new}_")}


def packaged_spaces() -> list[str]:
    """Names of the search spaces shipped in the ``studies`` package."""
    from importlib.resources import files

    return sorted(f.name[:-5] for f in files("studies").iterdir() if f.name.endswith(".yaml"))


@dataclass
class Param:
    name: str
    type: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    choices: list[Any] | None = None
    at_most: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"type": self.type}
        if self.type == "categorical":
            d["choices"] = self.choices
        else:
            d.update(low=self.low, high=self.high)
            if self.log:
                d["log"] = True
            if self.step is not None:
                d["step"] = self.step
        if self.at_most:
            d["at_most"] = self.at_most
        return d


@dataclass
class Space:
    algo: str
    params: dict[str, Param]
    fixed: dict[str, Any] = field(default_factory=dict)
    sources: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"algo": self.algo, "fixed": self.fixed,
                "space": {k: p.to_dict() for k, p in self.params.items()}}


# ------------------------------------------------------------------------- parsing
def _param(name: str, spec: Any, where: str) -> Param:
    if not isinstance(spec, dict) or spec.get("type") not in TYPES:
        raise UserError(f"search space {where}: '{name}' must be a mapping with type one of "
                        f"{', '.join(TYPES)}, got {spec!r}")
    unknown = set(spec) - {"type", "low", "high", "log", "step", "choices", "at_most"}
    if unknown:
        raise UserError(f"search space {where}: '{name}' has unknown field(s) {', '.join(sorted(unknown))}; "
                        f"use type, low, high, log, step, choices, at_most")
    p = Param(name, spec["type"], log=bool(spec.get("log", False)), step=spec.get("step"),
              at_most=spec.get("at_most"))
    if p.type == "categorical":
        choices = spec.get("choices")
        if not isinstance(choices, list) or not choices:
            raise UserError(f"search space {where}: categorical '{name}' needs a non-empty list of choices")
        p.choices = choices
    else:
        try:
            p.low, p.high = float(spec["low"]), float(spec["high"])
        except (KeyError, TypeError, ValueError):
            raise UserError(f"search space {where}: {p.type} '{name}' needs numeric low and high") from None
        if not p.low <= p.high:
            raise UserError(f"search space {where}: '{name}' has low {p.low} > high {p.high}")
        if p.log and p.low <= 0:
            raise UserError(f"search space {where}: '{name}' is log-scaled, so low must be > 0")
        if p.type == "int":
            p.low, p.high = int(p.low), int(p.high)
    if p.at_most is not None:
        _factors(p.at_most, where, name)
    return p


def _factors(expr: Any, where: str, name: str) -> list[str | int]:
    """``"n_steps * n_envs"`` -> ["n_steps", "n_envs"]; only names and integers."""
    out: list[str | int] = []
    for tok in str(expr).split("*"):
        tok = tok.strip()
        if tok.isdigit():
            out.append(int(tok))
        elif tok.isidentifier():
            out.append(tok)
        else:
            raise UserError(f"search space {where}: '{name}' at_most must be a product like "
                            f"'n_steps * n_envs', got {expr!r}")
    return out


def _read(path: Path, text: str | None = None) -> dict[str, Any]:
    if text is None:
        if not path.is_file():
            raise UserError(f"search-space file '{path}' does not exist; pass an existing YAML file to space "
                            f"or a packaged search-space name ({', '.join(packaged_spaces())})", settings=["space"])
        text = path.read_text()
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise UserError(f"search space file '{path}' is not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise UserError(f"search space file '{path}' must be a mapping with 'space:' (and optional 'fixed:')")
    unknown = set(data) - {"algo", "fixed", "space", "replace", "description", "notes"}
    if unknown:
        raise UserError(f"search space file '{path}' has unknown top-level key(s) {', '.join(sorted(unknown))}; "
                        f"use algo, fixed, space, replace, description")
    return data


def load_space(algo: str, user_file: Path | None = None) -> Space:
    """The algorithm's default space (by its registry ``space_name``), with ``user_file`` layered over it."""
    from bench.registry import get_algo

    space_name = get_algo(algo).space_name
    layers: list[tuple[Path, dict]] = []
    if user_file and not Path(user_file).exists() and space_resource(packaged_name(str(user_file))).is_file():
        # a packaged space by name (e.g. --space paper-tpe_ppo, or its old name): works from an installed wheel too
        name = packaged_name(str(user_file))
        user = _read(Path(f"studies/{name}.yaml"), space_resource(name).read_text())
        user_file = Path(f"studies/{name}.yaml")
    else:
        user = _read(Path(user_file)) if user_file else None
    if not (user and user.get("replace")):
        res = space_resource(space_name)
        if not res.is_file():
            raise UserError(f"no search-space file for '{algo}' (the studies package has no {space_name}.yaml; it has "
                            f"{', '.join(packaged_spaces()) or 'none'}); pass space FILE", settings=["space"])
        layers.append((Path(f"studies/{space_name}.yaml"), _read(Path(f"studies/{space_name}.yaml"),
                                                                 res.read_text())))
    if user is not None:
        layers.append((Path(user_file), user))
    params: dict[str, Param] = {}
    fixed: dict[str, Any] = {}
    for path, data in layers:
        if data.get("algo") not in (None, algo, space_name):
            raise UserError(f"search space file '{path}' is for algo '{data['algo']}', not '{algo}'; "
                            f"pass a space for {algo}")
        for name, spec in (data.get("space") or {}).items():
            if spec is None:
                params.pop(name, None)
            else:
                params[name] = _param(name, spec, str(path))
        fixed.update(data.get("fixed") or {})
    for name in list(fixed):
        if name in params:
            fixed.pop(name)  # a sampled parameter wins over a fixed one
    if not params:
        raise UserError(f"the search space for '{algo}' is empty; give at least one parameter under 'space:'")
    return Space(algo, params, fixed, [str(p) for p, _ in layers])


# ------------------------------------------------------------------------ sampling
def _label(value: Any) -> Any:
    """Optuna categorical choices must be scalars: lists/maps become JSON strings."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value, separators=(",", ":"))


def suggest(trial, space: Space, defaults: dict[str, Any] | None = None) -> dict[str, Any]:
    """Sample ``space`` on an Optuna trial; return the hyperparameters to train with."""
    values: dict[str, Any] = {}
    for name, p in space.params.items():
        if p.type == "float":
            values[name] = trial.suggest_float(name, p.low, p.high, log=p.log, step=p.step)
        elif p.type == "int":
            values[name] = trial.suggest_int(name, int(p.low), int(p.high), log=p.log, step=int(p.step or 1))
        else:
            labels = [_label(c) for c in p.choices]
            label = trial.suggest_categorical(name, labels)
            values[name] = p.choices[labels.index(label)]
    return apply_constraints(space, {**space.fixed, **values}, defaults)


def decode_params(space: Space, params: dict[str, Any], defaults: dict[str, Any] | None = None) -> dict[str, Any]:
    """Optuna's stored params (labels) -> hyperparameters, constraints applied."""
    values = dict(space.fixed)
    for name, value in params.items():
        p = space.params.get(name)
        if p is not None and p.type == "categorical":
            labels = [_label(c) for c in p.choices]
            value = p.choices[labels.index(value)] if value in labels else value
        values[name] = value
    return apply_constraints(space, values, defaults)


def apply_constraints(space: Space, values: dict[str, Any], defaults: dict[str, Any] | None = None) -> dict[str, Any]:
    """Clip each ``at_most`` parameter to its bound (e.g. batch_size <= n_steps * n_envs)."""
    out = dict(values)
    for name, p in space.params.items():
        if not p.at_most or name not in out:
            continue
        bound = 1
        for f in _factors(p.at_most, "", name):
            v = f if isinstance(f, int) else out.get(f, (defaults or {}).get(f, _SB3_DEFAULTS.get(f)))
            if v is None:
                raise UserError(f"search space: '{name}' at_most refers to '{f}', which is neither sampled "
                                f"nor fixed; add '{f}' under fixed:")
            bound *= int(v)
        if out[name] > bound:
            out[name] = type(out[name])(bound)
    return out


# class defaults the constraints may refer to when a space leaves them out
_SB3_DEFAULTS = {"n_envs": 1}


def midpoint(space: Space, defaults: dict[str, Any] | None = None) -> dict[str, Any]:
    """One valid point of the space (used to validate keys before a study starts)."""
    values = dict(space.fixed)
    for name, p in space.params.items():
        if p.type == "categorical":
            values[name] = p.choices[0]
        elif p.log:
            values[name] = math.sqrt(p.low * p.high)
        else:
            values[name] = (p.low + p.high) / 2
        if p.type == "int":
            values[name] = int(values[name])
    return apply_constraints(space, values, defaults)
