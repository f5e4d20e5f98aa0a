"""Hyperparameter presets: the YAML files in bench/hyperparams (``tuned``, ``seed001``, ``seed002``,
``sb3``) and the layers of one that apply to an (algorithm, env) pair."""

from __future__ import annotations

import difflib
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from bench.errors import UserError

PRESET_DIR = Path(__file__).parent.parent / "hyperparams"
DEFAULT_PRESET = "tuned"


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
            f"(it covers {', '.join(covered) or 'nothing'}); use preset {DEFAULT_PRESET} or another preset",
            settings=["preset"])
    return layers
