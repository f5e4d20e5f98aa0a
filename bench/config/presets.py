"""Hyperparameter presets: the YAML files in bench/hyperparams (``tuned``, ``paper-tpe``, ``paper-pg``,
``sb3``) and the layers of one that apply to an (algorithm, env) pair.  :data:`ALIASES` keeps the
presets' old names working."""

from __future__ import annotations

import difflib
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from bench.errors import UserError

PRESET_DIR = Path(__file__).parent.parent / "hyperparams"
DEFAULT_PRESET = "tuned"
ALIASES = {"seed001": "paper-tpe", "seed002": "paper-pg"}
"""Old preset names -> their files' names now, as the grids' (``bench.grid.spec.ALIASES``; issue 29: the
papers' numbers read like random seeds).  Committed manifests and studies record the old names, so an
old name stays a full preset name, without a warning: it resolves to the same file (the same
hyperparameters), and a run records the name it was given.  Paper 001's search spaces follow the
same table (``seed001_<algo>`` = ``paper-tpe_<algo>``, ``bench.tune.space``).  The old file names
``bench/hyperparams/seed001.yaml`` and ``seed002.yaml`` stay as comment-only pointers to the new ones
(committed reports link to them); nothing reads them."""


def canonical_preset(name: str) -> str:
    """The file name (stem) of preset ``name``: its new name for an old one, else ``name``."""
    return ALIASES.get(name, name)


def available_presets() -> list[str]:
    """The presets by their names now (old names: :data:`ALIASES`)."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml") if p.stem not in ALIASES)


def load_preset(name: str) -> dict[str, Any]:
    """Preset ``name`` (a name now or an old one) as data; the same object for both names."""
    stem = canonical_preset(name)
    if not (PRESET_DIR / f"{stem}.yaml").is_file():
        close = difflib.get_close_matches(name, [*available_presets(), *ALIASES], n=1)
        hint = f"did you mean '{canonical_preset(close[0])}'? " if close else ""  # an old name's match: its new name
        raise UserError(f"unknown preset '{name}': {hint}choose one of {', '.join(available_presets())}")
    return _read(stem)


@lru_cache(maxsize=None)
def _read(stem: str) -> dict[str, Any]:
    return yaml.safe_load((PRESET_DIR / f"{stem}.yaml").read_text()) or {}


def preset_layers(preset: str, algo: str, env: str) -> list[tuple[str, dict[str, Any]]]:
    """The preset's layers that apply to (algo, env), each with a label for errors."""
    data = load_preset(preset)
    file = f"{canonical_preset(preset)}.yaml"  # the label names the file the values come from
    if data.get("every_algorithm"):  # e.g. sb3: class defaults for any registered algorithm
        return [(f"{file} (class defaults)", {})]
    layers = []
    if algo in (data.get("algos") or {}):
        layers.append((f"{file} algos.{algo}", data["algos"][algo] or {}))
    env_block = (data.get("envs") or {}).get(env) or {}
    if algo in env_block:
        layers.append((f"{file} envs.{env}.{algo}", env_block[algo] or {}))
    if not layers and preset != DEFAULT_PRESET:
        covered = sorted(f"{a}/{e}" for e, block in (data.get("envs") or {}).items() for a in block)
        raise UserError(
            f"preset '{preset}' has no hyperparameters for algo '{algo}' on '{env}' "
            f"(it covers {', '.join(covered) or 'nothing'}); use preset {DEFAULT_PRESET} or another preset",
            settings=["preset"])
    return layers
