"""Grids as data: a YAML file names envs, algos, seeds, budgets, preset, overrides, eval settings.

Shipped grids live in ``bench/grids/<name>.yaml`` and are addressed by name
(``bench grid --grid paper-pg``); any other YAML file is addressed by its path.  The grids of the
three papers are named by their content (:data:`ALIASES` keeps their old names working).
A grid is validated against the registries when it is loaded, so an unknown
algorithm, env or key is one line before anything runs.

Keys (all but ``envs``, ``algos``, ``timesteps`` optional)::

    description: one line
    envs: [Hopper-v5]
    algos: [ppo, sac]
    seeds: 0-1                 # or [0, 1]
    timesteps: 20000           # default budget per run
    budgets:                   # per env or per env/algo, overriding `timesteps`
      Hopper-v5/sac: 10000
    preset: tuned
    backend: sb3               # or sbx (bench.backend: SBX's class for every algo of the grid)
    overrides: {gamma: 0.99}   # applied to every algo that has the key
    algo_overrides: {ppo: {n_steps: 64}}
    smoke_overrides: false     # apply the registry's tiny-run overrides (AlgoEntry.smoke)
    eval: {freq: 10000, episodes: 5}   # periodic evaluation (default per env)
    test_episodes: 10          # test episodes per final model
    smoke_budget: false        # true: tables say this is a smoke budget, not a benchmark result
    variants:                  # named variants, each run on its own with --variant NAME (own --out)
      rsi: {overrides: {rsi: true}}       # a variant's keys replace the grid's (any key above)
      ppo: {algos: [ppo]}

A grid with ``variants`` is an ablation: every variant is the same algorithm with other settings,
and ``bench grid`` compares algorithms, so each variant is a grid of its own (``Grid.variant``,
named ``<grid>/<variant>``) in its own folder; the grid itself runs only through a variant.
"""

from __future__ import annotations

import difflib
import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bench.errors import BenchWarning, UserError
from bench.io import read_yaml
from bench.paths import shown_path

GRID_DIR = Path(__file__).resolve().parent.parent / "grids"
KEYS = {"description", "envs", "algos", "seeds", "timesteps", "budgets", "preset", "backend", "overrides",
        "algo_overrides", "smoke_overrides", "eval", "test_episodes", "smoke_budget", "variants"}
EVAL_KEYS = {"freq", "episodes"}
ALIASES = {"seed000": "paper-cto-rl", "seed001": "paper-tpe", "seed002": "paper-pg"}
"""Old names of shipped grids -> their files' names now (issue 29: the papers' numbers read like
random seeds, as in ``results/seed001-tuned/.../seed1/``).  An old name still loads, with one ``warning:`` line, and the grid
keeps that old name: its default ``--out`` folder and its tables' captions ("Budget of grid
seed001") are those of before, so committed outputs regenerate byte for byte."""


@dataclass(frozen=True)
class Grid:
    name: str
    envs: tuple[str, ...]
    algos: tuple[str, ...]
    seeds: tuple[int, ...] = (0, 1)
    timesteps: int = 20_000
    budgets: dict[str, int] = field(default_factory=dict)
    preset: str = "tuned"
    overrides: dict[str, Any] = field(default_factory=dict)
    algo_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    smoke_overrides: bool = False
    eval_freq: int | None = None
    eval_episodes: int | None = None
    test_episodes: int = 10
    smoke_budget: bool = False
    description: str = ""
    source: str = ""
    backend: str = "sb3"
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)  # name -> the variant's grid data

    def variant(self, name: str) -> "Grid":
        """The grid of variant ``name``: the file's keys with the variant's replacing them."""
        if name not in self.variants:
            have = f"use one of {', '.join(self.variants)}" if self.variants else "it has none"
            raise UserError(f"grid '{self.source or self.name}' has no variant '{name}'; {have}")
        try:
            return from_dict(self.variants[name], name=f"{self.name}/{name}", source=self.source)
        except UserError as exc:
            raise UserError(f"variant '{name}': {exc}") from None

    def budget(self, env: str, algo: str) -> int:
        return int(self.budgets.get(f"{env}/{algo}", self.budgets.get(env, self.timesteps)))

    def cell_overrides(self, algo: str) -> dict[str, Any]:
        """Hyperparameter overrides of one algorithm's cells (smoke < overrides < algo_overrides)."""
        from bench.config import algo_schema
        from bench.registry import get_algo

        schema = algo_schema(algo)
        out = dict(get_algo(algo).smoke) if self.smoke_overrides else {}
        out.update({k: v for k, v in self.overrides.items() if k in schema})
        out.update(self.algo_overrides.get(algo, {}))
        return out

    def specs(self, out: Path) -> list:
        """One :class:`bench.config.RunSpec` per (env, algo, seed), in grid order."""
        from bench.config import RunSpec

        return [RunSpec(env=e, algo=a, seed=s, timesteps=self.budget(e, a), preset=self.preset,
                        overrides=self.cell_overrides(a), out=Path(out), eval_freq=self.eval_freq,
                        eval_episodes=self.eval_episodes, progress=False, backend=self.backend)
                for e in self.envs for a in self.algos for s in self.seeds]

    def total_steps(self) -> int:
        return sum(self.budget(e, a) for e in self.envs for a in self.algos) * len(self.seeds)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "description": self.description, "envs": list(self.envs),
                "algos": list(self.algos), "seeds": list(self.seeds), "timesteps": self.timesteps,
                "budgets": dict(self.budgets), "preset": self.preset, "backend": self.backend,
                "overrides": dict(self.overrides),
                "algo_overrides": {k: dict(v) for k, v in self.algo_overrides.items()},
                "smoke_overrides": self.smoke_overrides,
                "eval": {"freq": self.eval_freq, "episodes": self.eval_episodes},
                "test_episodes": self.test_episodes, "smoke_budget": self.smoke_budget,
                "source": shown_path(self.source) if self.source else self.source}

    def with_changes(self, **changes: Any) -> "Grid":
        """A copy with some fields replaced, validated again."""
        return validate(replace(self, **changes))


def shipped_grids() -> list[str]:
    return sorted(p.stem for p in GRID_DIR.glob("*.yaml"))


def load_grid(name_or_path: str | Path) -> Grid:
    """A shipped grid by name, or a grid YAML file by path; validated against the registries."""
    text = str(name_or_path)
    path = Path(text)
    name = None
    if not (path.suffix in (".yaml", ".yml") or path.is_file() or "/" in text):
        if text in ALIASES:
            warnings.warn(f"grid {text} is deprecated; use {ALIASES[text]}", BenchWarning, stacklevel=2)
            name = text
        path = GRID_DIR / f"{ALIASES.get(text, text)}.yaml"
        if not path.is_file():
            close = difflib.get_close_matches(text, [*shipped_grids(), *ALIASES], n=3, cutoff=0.3)
            close = list(dict.fromkeys(ALIASES.get(c, c) for c in close))  # an old name's match: its new name
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise UserError(f"unknown grid '{text}': {hint}use one of {', '.join(shipped_grids())} "
                            f"or the path of a grid YAML file")
    if path.is_dir():
        raise UserError(f"grid file '{path}' is a folder, not a YAML file; pass a shipped grid name "
                        f"({', '.join(shipped_grids())}) or the path of a grid YAML file")
    if not path.is_file():
        raise UserError(f"grid file '{path}' does not exist; pass a shipped grid name "
                        f"({', '.join(shipped_grids())}) or an existing YAML file")
    return from_dict(read_yaml(path, "grid file"), name=name or path.stem, source=str(path))


def from_dict(data: Any, name: str, source: str = "") -> Grid:
    where = f"grid '{source or name}'"
    if not isinstance(data, dict):
        raise UserError(f"{where} must be a YAML mapping with envs, algos and timesteps; fix the file")
    unknown = sorted(set(map(str, data)) - KEYS)
    if unknown:
        close = difflib.get_close_matches(unknown[0], sorted(KEYS), n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise UserError(f"unknown key '{unknown[0]}' in {where}: {hint}valid keys are {', '.join(sorted(KEYS))}")
    for key in ("envs", "algos", "timesteps"):
        if key not in data:
            raise UserError(f"{where} has no '{key}'; add it (see bench/grids/main.yaml)")
    variants = _variants(data, where)
    ev = data.get("eval") or {}
    if not isinstance(ev, dict) or set(ev) - EVAL_KEYS:
        raise UserError(f"'eval' in {where} must be a mapping with keys freq, episodes; fix the file")
    grid = Grid(name=name, envs=tuple(_names(data["envs"], "envs", where)),
                algos=tuple(_names(data["algos"], "algos", where)),
                seeds=tuple(_seeds(data.get("seeds", "0-1"), where)),
                timesteps=data["timesteps"], budgets=dict(data.get("budgets") or {}),
                preset=str(data.get("preset") or "tuned"), overrides=dict(data.get("overrides") or {}),
                algo_overrides={str(k): dict(v or {}) for k, v in (data.get("algo_overrides") or {}).items()},
                smoke_overrides=bool(data.get("smoke_overrides", False)),
                eval_freq=ev.get("freq"), eval_episodes=ev.get("episodes"),
                test_episodes=data.get("test_episodes", 10), smoke_budget=bool(data.get("smoke_budget", False)),
                description=str(data.get("description") or ""), source=source,
                backend=str(data.get("backend") or "sb3"), variants=variants)
    for v in variants:  # each variant checked when the file loads: a bad one is one line before anything runs
        grid.variant(v)
    return validate(grid)


def _variants(data: dict, where: str) -> dict[str, dict[str, Any]]:
    """``variants``: name -> the grid's data with the variant's keys replacing the grid's."""
    raw = data.get("variants") or {}
    if not isinstance(raw, dict) or not all(isinstance(v, dict) for v in raw.values()):
        raise UserError(f"'variants' in {where} must map each variant's name to a mapping of grid keys; fix the file")
    base = {k: v for k, v in data.items() if k != "variants"}
    for name, keys in raw.items():
        if "variants" in keys:
            raise UserError(f"variant '{name}' in {where} has its own 'variants'; variants do not nest")
    return {str(name): {**base, **keys} for name, keys in raw.items()}


def validate(grid: Grid) -> Grid:
    """Check every name, budget and key against the registries; canonical names back."""
    from bench.config import algo_schema, resolve_hyperparams
    from bench.config import validate as validate_layer
    from bench.backend import check_backend
    from bench.registry import get_algo, get_env

    where = f"grid '{grid.source or grid.name}'"
    envs = tuple(get_env(e).id for e in grid.envs)
    algos = tuple(get_algo(a).name for a in grid.algos)
    for key, names in (("envs", envs), ("algos", algos), ("seeds", grid.seeds)):
        twice = sorted({str(n) for n in names if list(names).count(n) > 1})
        if twice:
            raise UserError(f"{where} names {key[:-1]} {twice[0]} more than once in '{key}'; name each "
                            f"{key[:-1]} once (a repeated cell would be trained and counted twice)")
    for e in envs:
        for a in algos:
            get_algo(a).check_env(get_env(e))
    for a in algos:  # a backend (bench.backend) that lacks an algorithm of the grid: before any cell runs
        check_backend(grid.backend, get_algo(a))
    _positive(grid.timesteps, "timesteps", where)
    for key, value in grid.budgets.items():
        env, _, algo = str(key).partition("/")
        if env not in envs or (algo and algo not in algos):
            raise UserError(f"budget key '{key}' in {where} names no env (or env/algo) of the grid; "
                            f"use one of {', '.join(envs)} or env/algo")
        _positive(value, f"budgets.{key}", where)
    _positive(grid.test_episodes, "test_episodes", where, allow_zero=True)
    if grid.eval_freq is not None:
        _positive(grid.eval_freq, "eval.freq", where, allow_zero=True)
    if grid.eval_episodes is not None:
        _positive(grid.eval_episodes, "eval.episodes", where)
    for key in grid.overrides:
        if not any(key in algo_schema(a) for a in algos):
            raise UserError(f"override '{key}' in {where} is a hyperparameter of none of "
                            f"{', '.join(algos)}; see `bench list --algo <algo>` for the keys")
    for algo in grid.algo_overrides:
        if algo not in algos:
            raise UserError(f"algo_overrides.{algo} in {where} names no algorithm of the grid "
                            f"({', '.join(algos)}); fix the file")
    grid = replace(grid, envs=envs, algos=algos)
    for a in algos:  # the grid's own overrides, named as the grid's (not as --set) when out of range
        validate_layer(a, grid.cell_overrides(a), f"overrides of {where}")
    for e in envs:
        for a in algos:
            resolve_hyperparams(a, e, grid.preset, None, grid.cell_overrides(a))
    return grid


def _names(value: Any, key: str, where: str) -> list[str]:
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise UserError(f"'{key}' in {where} must be a non-empty list of names; fix the file")
    return value


def _seeds(value: Any, where: str = "the grid file") -> list[int]:
    from bench.grid.pool import parse_seeds

    if isinstance(value, list):
        value = ",".join(str(v) for v in value)
    return parse_seeds(str(value), name=f"'seeds' in {where}", unique=True)


def _positive(value: Any, key: str, where: str, allow_zero: bool = False) -> None:
    ok = isinstance(value, int) and not isinstance(value, bool) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        need = "a non-negative" if allow_zero else "a positive"
        raise UserError(f"'{key}' in {where} must be {need} integer, got {value!r}; fix the budget")


def budget_note(grid: Grid) -> list[str]:
    """What each budget means: policy updates (on-policy) or steps before/after learning starts."""
    from bench.config import resolve_hyperparams
    from bench.registry import get_algo

    from bench.train import rounded_budget

    lines = []
    for env in grid.envs:
        for algo in grid.algos:
            asked = grid.budget(env, algo)
            hp = resolve_hyperparams(algo, env, grid.preset, None, grid.cell_overrides(algo))
            t = rounded_budget(get_algo(algo), hp, asked)  # what the cells train: whole rollouts / vector steps
            steps = f"{t} steps" + (f" ({asked} asked, rounded up to whole {_chunk(get_algo(algo), hp)})"
                                    if t != asked else "")
            if get_algo(algo).kind == "on_policy" and hp.get("n_steps"):
                rollout = int(hp["n_steps"]) * int(hp.get("n_envs") or 1)
                lines.append(f"{env} {algo}: {steps} = {math.ceil(t / rollout)} policy updates "
                             f"(rollouts of {rollout} steps)")
            elif "learning_starts" in hp:
                ls = int(hp["learning_starts"])
                lines.append(f"{env} {algo}: {steps} = {min(t, ls)} random steps before learning starts, "
                             f"{max(0, t - ls)} with gradient updates")
            else:
                lines.append(f"{env} {algo}: {steps}")
    return lines


def _chunk(algo, hp: dict[str, Any]) -> str:
    n_envs = int(hp.get("n_envs") or 1)
    if algo.kind == "on_policy":
        return f"rollouts of {int(hp.get('n_steps') or 1) * n_envs} steps"
    return f"vector steps of {n_envs} envs"
