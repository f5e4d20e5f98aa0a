"""What :func:`bench.train.train` checks about its run folder before it builds anything, and the
folders a failed build made, removed again: whether an old run can be resumed to this spec
(``--resume`` / ``--force``: :meth:`bench.runfolder.RunFolder.decide`), the step count a budget ends on,
and the clean-up.  The spec's own
checks are :mod:`bench.preflight`.  Split from bench/train.py; every name is importable from
:mod:`bench.train` too.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

from bench.config import RunSpec
from bench.registry import AlgoEntry
from bench.runfolder import RunFolder, Wanted, jsonish as _jsonish  # noqa: F401 - _jsonish: bench.train's


def rounded_budget(algo: AlgoEntry, hp: dict[str, Any], timesteps: int) -> int:
    """The step count ``model.learn(timesteps)`` ends on: whole rollouts of
    ``n_steps * n_envs`` for on-policy algorithms, whole vector steps of ``n_envs`` otherwise."""
    chunk = int(hp["n_envs"]) * (int(hp.get("n_steps") or 1) if algo.kind == "on_policy" else 1)
    return math.ceil(timesteps / chunk) * chunk


def wanted(spec: RunSpec, algo: AlgoEntry, hp: dict[str, Any]) -> Wanted:
    """What ``spec`` trains, as :meth:`bench.runfolder.RunFolder.decide` compares it with a manifest."""
    return Wanted(env=spec.env, algo=spec.algo, seed=spec.seed, timesteps=spec.timesteps,
                  target=rounded_budget(algo, hp, spec.timesteps), hyperparams=hp, backend=spec.backend)


def _prepare_run_dir(run_dir: Path, spec: RunSpec, algo: AlgoEntry,
                     hp: dict[str, Any]) -> tuple[dict[str, Any] | None, bool]:
    """Check the run folder against --resume/--force (:meth:`bench.runfolder.RunFolder.decide`,
    every refusal an error).

    Returns ``(old manifest or None, done)``; ``done`` means the run is already
    complete at the requested budget and there is nothing to do.  Writes nothing
    (``--force`` removes the old folder later, once the new run has been built).
    """
    decision = RunFolder(run_dir).decide(wanted(spec, algo, hp), resume=spec.resume, force=spec.force)
    return decision.manifest, decision.action == "done"


def _first_missing(path: Path) -> Path | None:
    """The outermost folder of ``path`` that does not exist yet (removed again if the build fails)."""
    missing = None
    for p in [path, *path.parents]:
        if p.exists():
            break
        missing = p
    return missing


def _remove_created(run_dir: Path, created: Path) -> None:
    """Undo the folders a failed build made: ``run_dir`` itself, then each parent up to
    ``created`` only while it is empty.  The parents are shared: another worker of the same
    grid may have made its own run folder in them meanwhile (a sibling seed started at the
    same moment), and that folder is not ours to delete."""
    shutil.rmtree(run_dir, ignore_errors=True)
    _remove_empty_parents(run_dir, created)


def _remove_empty_parents(run_dir: Path, created: Path) -> None:
    for parent in run_dir.parents:
        if not parent.is_relative_to(created):
            break
        try:
            parent.rmdir()  # only if empty
        except OSError:
            break
