"""The step kinds that are not ``bench`` commands, and what every kind leaves behind.

A campaign step runs the suite's code in one of three ways, one rule for all:

* a ``bench`` command (:data:`COMMAND_KINDS`: grid, evaluate, report, tune, cto): its argv goes
  through the command's own parser and function (:mod:`bench.campaign.spec`);
* ``module``: one of the suite's own ``python -m bench.<...>`` analysis entry points, run in this
  process as ``main(argv)`` (an int); only modules under ``bench.`` that define ``main``;
* ``script``: a research script under ``scripts/`` (the ones behind a report, which stay scripts:
  CONTRIBUTING.md), run with this Python in a subprocess whose folder is the repository root.

and a fourth that runs no code of the suite: ``copy``, a finished ``bench grid --out`` folder
copied whole (run folders with their checkpoints) to a new ``out``, which a later grid step
continues at a larger budget (the CTO-RL ablation's 1 M extensions).  The copy goes into a staging
folder beside ``out`` and is renamed into place, so ``out`` is whole or absent; an existing ``out``
is never copied over.

A module or script step's settings other than :data:`OWN_KEYS` become ``--flag value`` (a switch
``true``: ``--flag``; a list: one flag followed by its values, argparse's ``nargs``).  Its paths put
under the root are the settings of :data:`PATHS` and those it names in
``paths``; ``outputs`` lists the files it writes, which the skip rule checks.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path, PurePosixPath
from types import SimpleNamespace
from typing import Any

from bench.errors import UserError

REPO = Path(__file__).resolve().parents[2]
COMMAND_KINDS = ("grid", "evaluate", "report", "tune", "cto")
OTHER_KINDS = ("module", "script", "copy")
#: settings that are paths of the committed layout (put under the run's root; ``storage`` unless a URL)
PATHS = ("out", "report_dir", "runs", "episodes_table", "storage", "init", "robustness", "starts", "source")
#: a module or script step's own keys (never passed to it as flags)
OWN_KEYS = ("module", "script", "outputs", "paths", "from_repository")
MODULE = re.compile(r"^bench(\.[A-Za-z_][A-Za-z0-9_]*)+$")


def command_line(kind: str, argv: list[str]) -> list[str]:
    """The shell command a step's argv stands for (``bench ...`` for a command kind)."""
    return ["bench", *argv] if kind in COMMAND_KINDS else list(argv)


def check_target(step, at: str) -> None:
    """A module step names a ``bench.`` module with ``main``; a script step a Python file under scripts/."""
    if step.kind == "module":
        name = str(step.settings["module"])
        if not MODULE.match(name):
            raise UserError(f"{at}: module '{name}' is not under bench.; a module step runs only the suite's own "
                            f"`python -m bench.<...>` entry points (e.g. bench.ctorl.curves); run a file under "
                            f"scripts/ as a script step")
        import importlib

        try:
            main = getattr(importlib.import_module(name), "main", None)
        except ImportError as exc:
            raise UserError(f"{at}: module '{name}' cannot be imported ({exc}); fix its name") from None
        if not callable(main):
            raise UserError(f"{at}: module '{name}' has no main(argv); a module step runs `python -m` entry points")
    if step.kind == "script":
        p = PurePosixPath(str(step.settings["script"]))
        if p.is_absolute() or ".." in p.parts or p.parts[:1] != ("scripts",) or p.suffix != ".py":
            raise UserError(f"{at}: script '{p}' is not a Python file under scripts/; a script step runs only the "
                            f"suite's research scripts (e.g. scripts/cto-rl/track.py), a bench module is a module "
                            f"step")
        if not (REPO / p).is_file():
            raise UserError(f"{at}: script '{p}' does not exist in {REPO.name}/scripts/; fix its path")


def other_argv(step, root: Path, rooted, absolute: bool = False) -> list[str]:
    """``python -m MODULE --flag value ...``, ``python SCRIPT ...`` or ``cp -a SOURCE OUT`` (paths
    under ``root``; ``absolute``: resolved, for a script that runs from the repository root)."""
    def path(value) -> str:
        p = rooted(root, str(value))
        return str(p.resolve()) if absolute else str(p)

    s = step.settings
    if step.kind == "copy":
        return ["cp", "-a", path(s["source"]), path(s["out"])]
    paths = set(PATHS) | set(s.get("paths") or [])
    head = ["python", "-m", str(s["module"])] if step.kind == "module" else [
        "python", str(REPO / s["script"]) if absolute else str(s["script"])]
    argv = head
    for key, value in s.items():
        if key in OWN_KEYS:
            continue
        flag = "--" + key.replace("_", "-")
        values = value if isinstance(value, list) else [value]
        if isinstance(value, bool):
            argv += [flag] if value else []
            continue
        argv += [flag] + [path(v) if key in paths else _scalar(v) for v in values]
    return argv


def _scalar(value: Any) -> str:
    if isinstance(value, (dict, list)):
        raise UserError(f"a module or script setting takes a value or a list of values, got {value!r}; fix it")
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


def prepare(step, argv: list[str], root: Path, rooted) -> SimpleNamespace:
    """A non-command step's arguments as a command's would be: ``func(args) -> int`` and its outputs."""
    outs = [rooted(root, str(p)) for p in step.settings.get("outputs") or []]
    if step.kind == "copy":
        return SimpleNamespace(func=lambda _a: copy_grid(Path(argv[2]), Path(argv[3])),
                               outputs=[Path(argv[3]) / "grid.json"])
    if step.kind == "module":
        return SimpleNamespace(func=lambda _a: run_module(argv[2], argv[3:]), outputs=outs)
    executed = other_argv(step, root, rooted, absolute=True)
    return SimpleNamespace(func=lambda _a: run_script(executed[1:]), outputs=outs)


def run_module(name: str, argv: list[str]) -> int:
    """``main(argv)`` of a ``bench.`` module in this process; argparse's exit becomes its status."""
    import importlib

    try:
        return int(importlib.import_module(name).main(argv) or 0)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 2


def run_script(argv: list[str]) -> int:
    """A script under scripts/ with this Python, from the repository root (the suite on PYTHONPATH)."""
    path = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    return subprocess.run([sys.executable, *argv], cwd=REPO, env={**os.environ, "PYTHONPATH": path}).returncode


def copy_grid(source: Path, out: Path) -> int:
    """``source`` (a finished grid folder: grid.json and run folders with checkpoints) copied to ``out``,
    whole or not at all (a staging folder beside ``out``, renamed into place).  Hand-written:
    :func:`shutil.copytree` copies, nothing in the standard library makes the copy atomic."""
    from bench.runfolder import find_runs

    if not (source / "grid.json").is_file():
        raise UserError(f"copy source '{source}' is no finished grid folder (no grid.json); run the grid step "
                        f"that writes it first", settings=["source"])
    if not find_runs(source):
        raise UserError(f"copy source '{source}' holds no run folder; run the grid step that writes it first",
                        settings=["source"])
    if out.exists():
        raise UserError(f"copy target '{out}' exists; it may hold runs continued since the copy: move it away to "
                        f"copy '{source}' again", settings=["out"])
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = out.parent / f".{out.name}.copy-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    try:
        shutil.copytree(source, staging, symlinks=True, ignore=shutil.ignore_patterns("*.lock", ".*.new-*"))
        os.replace(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    print(f"copied {source} -> {out}")
    return 0


def outputs(step, args) -> list[Path]:
    """The files a finished step leaves, from its parsed arguments."""
    kind = step.kind
    if kind in OTHER_KINDS:
        return list(args.outputs)
    if kind == "grid":
        report = Path(args.report_dir) if args.report_dir is not None else Path(args.out) / "tables"
        return [Path(args.out) / "grid.json", report / "episodes.csv"]
    if kind == "tune":
        if args.tables:
            return [Path(args.out) / "table2_test_rewards.csv"]
        study = args.study_name or f"{args.algo}-{args.env}"
        return [Path(args.report_dir) / study / "summary.md"]
    if kind == "cto":
        if args.robustness is not None:  # bench cto's own spellings of the task (jumpup, jump-up)
            task = {"jumpup": "jump_up", "jump-up": "jump_up"}.get(args.task.lower(), args.task.lower())
            return [Path(args.report_dir) / f"{task}_robustness.json"]
        methods = ["curricular"] + ([] if args.no_vanilla else ["vanilla"])
        from bench.runfolder import MANIFEST

        return [Path(args.out) / m / MANIFEST for m in methods]
    name = "episodes.csv" if kind == "evaluate" else "report.md"
    return [Path(args.report_dir) / name]


def check_settings(step, at: str) -> None:
    """What a tune or cto step needs beyond its REQUIRED settings (its mode decides)."""
    s = step.settings
    need = []
    if step.kind == "tune":
        need = ["out"] + ([] if s.get("tables") else ["report_dir"])
    if step.kind == "cto":
        need = ["report_dir"] if s.get("robustness") else ["out"]
    missing = [k for k in need if s.get(k) in (None, "")]
    if missing:
        raise UserError(f"{at} ({step.kind}) needs '{missing[0]}'; add it (without it bench {step.kind} writes "
                        f"beside the campaign's root)")
    if step.kind in ("module", "script"):
        outs = s.get("outputs")
        if not isinstance(outs, list) or not outs or not all(isinstance(o, str) for o in outs):
            raise UserError(f"{at} ({step.kind}) needs 'outputs': the list of files it writes (the skip rule checks "
                            f"them); add it")
