"""Campaign files: a study as data, an ordered list of ``bench`` steps.

Shipped campaigns live in ``bench/campaigns/<name>.yaml`` and are addressed by name (``bench
campaign run cto-rl-ablation``); any other YAML file by its path.  A file::

    name: paper-pg                     # optional: the file's stem
    description: one line
    steps:
      - name: train                    # optional where the step's kind is unique (it is then its name)
        kind: grid                     # grid | evaluate | report | tune | cto: the bench command the step
                                       #   runs (module | script | copy: bench.campaign.kinds)
        grid: paper-pg                 # then the command's settings, each named as its flag without
        out: results/seed002           #   the dashes (--report-dir: report_dir), a switch as true
        report_dir: reports/seed002/grid
        workers: 2
      - kind: report
        runs: results/seed002
        episodes_table: reports/seed002/grid/episodes.csv
        report_dir: reports/seed002/report

A ``grid`` step may name ``variants: all`` (or a list) instead of one ``variant``: it stands for
one step per variant, ``<name>/<variant>``, whose ``out`` and ``report_dir`` say ``{variant}``; any
other step may name ``variants`` as a list, ``{variant}`` filled in each of its settings.  A path a
step lists in ``from_repository`` is a committed input, read from the repository and never put under
the root.  Top-level keys starting with ``x-`` hold YAML anchors (settings several steps share).

The paths of :data:`PATHS` name the committed layout relative to the repository root; a run puts
them under its root (:func:`bench.campaign.run.rooted`), so a rerun never touches ``results/``
unless its root is the repository itself.  A ``grid`` file path is read from the current folder.
Every setting maps onto the step's command and is parsed by that command's own parser
(:meth:`Campaign.commands`): nothing of ``bench grid``, ``evaluate`` or ``report`` is written again.
"""

from __future__ import annotations

import difflib
import json
import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from bench.campaign.kinds import COMMAND_KINDS, OTHER_KINDS, PATHS
from bench.errors import UserError

CAMPAIGN_DIR = Path(__file__).resolve().parent.parent / "campaigns"
KINDS = COMMAND_KINDS + OTHER_KINDS
#: the settings each kind needs: without them its command would write beside the committed results
REQUIRED = {"grid": ("grid", "out"), "evaluate": ("runs", "report_dir"), "report": ("runs", "report_dir"),
            "tune": ("storage",), "cto": ("task",), "module": ("module", "outputs"),
            "script": ("script", "outputs"), "copy": ("source", "out")}
#: the command's options a campaign decides itself, with where to say them instead
REFUSED = {"help": "", "status": "use `bench campaign status`",
           "force": "rerun a step with `bench campaign run NAME --only STEP`",
           "resume": "a campaign always resumes",
           "allow_dirty": "run the campaign with `bench campaign run NAME --allow-dirty`",
           "quiet": "run the campaign with `bench campaign run NAME --quiet`", "synthetic": ""}
#: options refused for one kind only
REFUSED_BY_KIND = {"grid": {"tables": "the grid step writes them"},
                   **{"cto": {k: "a check that is no step of a study; run it as `bench cto` itself"
                              for k in ("measure", "replay", "summarize")}}}
#: a step's key listing paths among its settings that are committed inputs: read from the repository, never rooted
FROM_REPO = "from_repository"
STEP_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
TOP_KEYS = {"name", "description", "steps"}


@dataclass(frozen=True)
class Step:
    """One step: its name (``train``, or ``train/<variant>`` from a ``variants`` step), the file's
    step it comes from (``group``), its kind and its settings as the file gives them."""

    name: str
    group: str
    kind: str
    settings: dict[str, Any]


@dataclass(frozen=True)
class Campaign:
    name: str
    description: str
    source: str
    steps: tuple[Step, ...]

    def select(self, name: str) -> list[Step]:
        """The steps ``name`` names: one step, or every step of a ``variants`` step's group."""
        found = [s for s in self.steps if name in (s.name, s.group)]
        if not found:
            names = list(dict.fromkeys(n for s in self.steps for n in (s.group, s.name)))
            close = difflib.get_close_matches(name, names, n=3, cutoff=0.4)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise UserError(f"campaign {self.name} has no step '{name}'; {hint}use one of {', '.join(names)} "
                            f"(`bench campaign show {self.name}`)")
        return found

    def commands(self, parser, root: Path) -> list[tuple[Step, list[str]]]:
        """Each step with its ``bench`` argv (without ``bench``), paths under ``root``, checked against
        its command's parser (``parser.commands[kind]``): an unknown or refused setting is an error."""
        from bench.campaign.kinds import other_argv

        return [(s, step_argv(self.name, s, parser.commands[s.kind], root) if s.kind in COMMAND_KINDS
                 else other_argv(s, root, lambda r, p, s=s: rooted(r, p, s))) for s in self.steps]


def shipped_campaigns() -> list[str]:
    return sorted(p.stem for p in CAMPAIGN_DIR.glob("*.yaml"))


def load_campaign(name_or_path: str | Path) -> Campaign:
    """A shipped campaign by name, or a campaign YAML file by path, validated (kinds, keys, grids and
    their variants) before anything runs."""
    from bench.io import read_yaml

    path = Path(name_or_path)
    shipped = shipped_campaigns()
    if not path.is_file() and path.suffix not in (".yaml", ".yml") and "/" not in str(path):
        if str(path) not in shipped:
            close = difflib.get_close_matches(str(path), shipped, n=3, cutoff=0.4)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise UserError(f"unknown campaign '{path}': {hint}use one of {', '.join(shipped)} (`bench campaign "
                            f"list`) or the path of a campaign YAML file")
        path = CAMPAIGN_DIR / f"{path}.yaml"
    elif not path.is_file():
        raise UserError(f"campaign file '{path}' does not exist or is no file; pass a shipped campaign "
                        f"({', '.join(shipped)}) or an existing YAML file")
    data = read_yaml(path, "campaign file")
    return from_dict(data, default_name=path.stem, source=str(path))


def from_dict(data: Any, default_name: str, source: str = "") -> Campaign:
    where = f"campaign '{source or default_name}'"
    if not isinstance(data, dict):
        raise UserError(f"{where} must be a YAML mapping with description and steps; fix the file")
    unknown = sorted(k for k in set(data) - TOP_KEYS if not str(k).startswith("x-"))  # x-: YAML anchors only
    if unknown:
        raise UserError(f"{where} has unknown key '{unknown[0]}'; its keys are {', '.join(sorted(TOP_KEYS))}")
    name = str(data.get("name") or default_name)
    if not STEP_NAME.match(name):
        raise UserError(f"{where}: name '{name}' may hold only letters, digits, '_', '.' and '-'; rename it")
    raw = data.get("steps")
    if not isinstance(raw, list) or not raw:
        raise UserError(f"{where} needs 'steps': a list of steps, each a mapping with a kind "
                        f"({', '.join(KINDS)}); add them")
    kinds = [s.get("kind") if isinstance(s, dict) else None for s in raw]
    steps: list[Step] = []
    for i, item in enumerate(raw, 1):
        steps.extend(_steps(item, i, kinds, where))
    names = [s.name for s in steps]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise UserError(f"{where} has two steps named '{twice[0]}'; give each step its own name")
    return Campaign(name, str(data.get("description") or ""), source, tuple(steps))


def _steps(item: Any, index: int, kinds: list, where: str) -> list[Step]:
    """The step(s) of the file's ``index``-th step: one, or one per variant."""
    if not isinstance(item, dict):
        raise UserError(f"{where}: step {index} must be a mapping with a kind ({', '.join(KINDS)}); fix the file")
    settings = dict(item)
    kind = settings.pop("kind", None)
    if kind not in KINDS:
        what = f"has unknown kind '{kind}'" if kind is not None else "has no kind"
        raise UserError(f"{where}: step {index} {what}; use one of {', '.join(KINDS)}")
    name = str(settings.pop("name", None) or (kind if kinds.count(kind) == 1 else ""))
    if not name:
        raise UserError(f"{where}: step {index} ({kind}) needs a name: the campaign has several {kind} steps")
    if not STEP_NAME.match(name):
        raise UserError(f"{where}: step name '{name}' may hold only letters, digits, '_', '.' and '-'; rename it")
    at = f"{where}, step '{name}'"
    missing = [k for k in REQUIRED[kind] if settings.get(k) in (None, "")]
    if missing:
        raise UserError(f"{at} ({kind}) needs '{missing[0]}'; add it (its settings: {', '.join(REQUIRED[kind])} "
                        f"at least)")
    from bench.campaign.kinds import check_settings, check_target

    check_settings(Step(name, name, kind, settings), at)
    repo = settings.get(FROM_REPO) or []
    given = {str(v) for k, x in settings.items() if k != FROM_REPO for v in (x if isinstance(x, list) else [x])}
    if not isinstance(repo, list) or not {str(r) for r in repo} <= given:
        raise UserError(f"{at}: '{FROM_REPO}' must list paths the step's settings name (committed inputs read "
                        f"from the repository, not from the root), got {repo!r}; fix it")
    for key in PATHS + tuple(settings.get("paths") or ()) + ("outputs",):
        for value in settings.get(key) if isinstance(settings.get(key), list) else [settings.get(key)]:
            if value is not None and not (key == "storage" and "://" in str(value)):
                _relative(value, key, at)
    if kind == "grid":
        return _grid_steps(name, settings, at)
    steps = [Step(name, name, kind, settings)] if "variants" not in settings else _variant_steps(name, kind,
                                                                                                 settings, at)
    for step in steps:
        check_target(step, f"{where}, step '{step.name}'")
    return steps


def _variant_steps(name: str, kind: str, settings: dict, at: str) -> list[Step]:
    """A non-grid step with ``variants: [a, b]``: one step ``<name>/<v>`` per name, ``{variant}`` filled in
    every setting."""
    names = settings.pop("variants")
    if not isinstance(names, list) or not names:
        raise UserError(f"{at}: 'variants' of a {kind} step must be a list of names; fix it")
    if "{variant}" not in str(settings):
        raise UserError(f"{at}: 'variants' needs {{variant}} in a setting (each variant its own folder); fix it")

    def fill(x, v):
        return [fill(i, v) for i in x] if isinstance(x, list) else str(x).replace("{variant}", v) if isinstance(
            x, str) else x

    return [Step(f"{name}/{v}", name, kind, {k: fill(x, str(v)) for k, x in settings.items()}) for v in names]


def _grid_steps(name: str, settings: dict, at: str) -> list[Step]:
    from bench.grid.spec import load_grid

    grid = load_grid(settings["grid"])
    variants = settings.pop("variants", None)
    if variants is None:
        if "variant" in settings:
            grid.variant(str(settings["variant"]))
        elif grid.variants:
            raise UserError(f"{at}: grid {grid.name} is a set of variants ({', '.join(grid.variants)}); "
                            f"name one as 'variant' or several as 'variants' (or all)")
        return [Step(name, name, "grid", settings)]
    if "variant" in settings:
        raise UserError(f"{at} names both 'variant' and 'variants'; keep one")
    names = list(grid.variants) if variants == "all" else variants
    if not isinstance(names, list) or not names:
        raise UserError(f"{at}: 'variants' must be all or a list of variant names of grid {grid.name}; fix it")
    for key in ("out", "report_dir"):
        if key in settings and "{variant}" not in str(settings[key]):
            raise UserError(f"{at}: '{key}' must contain {{variant}} (each variant into its own folder), "
                            f"e.g. {settings[key]}/{{variant}}")
    steps = []
    for v in map(str, names):
        grid.variant(v)
        filled = {k: (str(x).replace("{variant}", v) if k in PATHS else x) for k, x in settings.items()}
        steps.append(Step(f"{name}/{v}", name, "grid", {"grid": settings["grid"], "variant": v, **filled}))
    return steps


def _relative(value: Any, key: str, at: str) -> None:
    p = PurePosixPath(str(value))
    if not isinstance(value, str) or p.is_absolute() or ".." in p.parts:
        raise UserError(f"{at}: '{key}' must be a path relative to the repository root without '..' (the run "
                        f"puts it under its root), got {value!r}; fix it")


def step_argv(campaign: str, step: Step, parser, root: Path) -> list[str]:
    """``[kind, --flag, value, ...]``: the step's settings as its command's flags, in the file's order."""
    import argparse

    at = f"campaign {campaign}, step '{step.name}'"
    flags = {a.option_strings[0][2:].replace("-", "_"): a for a in parser._actions
             if a.option_strings and a.option_strings[0].startswith("--") and a.help != argparse.SUPPRESS}
    refused = {**REFUSED, **REFUSED_BY_KIND.get(step.kind, {})}
    argv = [step.kind]
    for key, value in step.settings.items():
        if key == FROM_REPO:
            continue
        if key in refused or key not in flags:
            why = refused.get(key) or f"bench {step.kind}'s settings: {', '.join(k for k in flags if k not in refused)}"
            raise UserError(f"{at} has {'unknown ' if key not in flags else ''}setting '{key}' "
                            f"(its kind is {step.kind}); {why}")
        action = flags[key]
        if key in PATHS and not (key == "storage" and "://" in str(value)):
            value = str(rooted(root, value, step))
        if action.nargs == 0:
            if not isinstance(value, bool):
                raise UserError(f"{at}: '{key}' is a switch; write true or false, not {value!r}")
            argv += [action.option_strings[0]] if value else []
            continue
        values = _values(value) if isinstance(action, argparse._AppendAction) else [value]
        for v in values:
            if isinstance(v, (list, dict)):
                raise UserError(f"{at}: '{key}' takes one value, got {v!r}; fix it")
            argv += [action.option_strings[0], _scalar(v)]
    return argv


def rooted(root: Path, path: str, step: Step | None = None) -> Path:
    """A campaign path under the run's root (``.``: the repository's own layout); a committed input the
    step names in ``from_repository`` stays the repository's."""
    repo = {str(p) for p in ((step.settings.get(FROM_REPO) or []) if step is not None else [])}
    return Path(path) if str(root) == "." or str(path) in repo else Path(root) / path


def _values(value: Any) -> list:
    """An append option's values: a list, or a mapping as ``key=value`` items (``set``)."""
    if isinstance(value, dict):
        return [f"{k}={_scalar(v)}" for k, v in value.items()]
    return list(value) if isinstance(value, list) else [value]


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return json.dumps(value) if isinstance(value, (list, dict)) else str(value)
