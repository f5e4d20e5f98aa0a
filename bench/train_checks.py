"""What :func:`bench.train.train` checks about its run folder before it builds anything, and the
folders a failed build made, removed again: whether an old run can be resumed to this spec
(``--resume`` / ``--force``), the step count a budget ends on, and the clean-up.  The spec's own
checks are :mod:`bench.preflight`.  Split from bench/train.py; every name is importable from
:mod:`bench.train` too.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

from bench.backend import check_resume_backend
from bench.config import RunSpec
from bench.errors import UserError
from bench.registry import AlgoEntry
from bench.runfolder import MANIFEST, ManifestError, RunFolder, changed_hyperparams, jsonish as _jsonish  # noqa: F401


def rounded_budget(algo: AlgoEntry, hp: dict[str, Any], timesteps: int) -> int:
    """The step count ``model.learn(timesteps)`` ends on: whole rollouts of
    ``n_steps * n_envs`` for on-policy algorithms, whole vector steps of ``n_envs`` otherwise."""
    chunk = int(hp["n_envs"]) * (int(hp.get("n_steps") or 1) if algo.kind == "on_policy" else 1)
    return math.ceil(timesteps / chunk) * chunk


def _prepare_run_dir(run_dir: Path, spec: RunSpec, algo: AlgoEntry,
                     hp: dict[str, Any]) -> tuple[dict[str, Any] | None, bool]:
    """Check the run folder against --resume/--force.

    Returns ``(old manifest or None, done)``; ``done`` means the run is already
    complete at the requested budget and there is nothing to do.  Writes nothing
    (``--force`` removes the old folder later, once the new run has been built).
    """
    folder = RunFolder(run_dir)
    if not folder.exists() or spec.force:
        return None, False
    folder.check_new(spec.resume, spec.force)
    if not folder.has_manifest():
        raise UserError(f"cannot resume: '{run_dir}' has no {MANIFEST}; use force to start it again",
                        settings=["force"])
    try:
        old = folder.read_manifest()
    except ManifestError as exc:
        raise UserError(f"cannot resume: {folder.manifest_path} is unreadable "
                        f"({exc.cause or 'not a JSON object'}); use force", settings=["force"]) from None
    return old, _check_resumable(old, spec, algo, hp, run_dir)


def _check_resumable(old: dict[str, Any], spec: RunSpec, algo: AlgoEntry, hp: dict[str, Any],
                     run_dir: Path) -> bool:
    """Raise UserError unless ``old`` can be resumed to ``spec``; True when already done."""
    for key in ("env", "algo", "seed"):
        if old.get(key) != getattr(spec, key):
            raise UserError(f"cannot resume '{run_dir}': it was run with {key}={old.get(key)!r}, "
                            f"not {getattr(spec, key)!r}")
    check_resume_backend(old, spec.backend, run_dir)
    old_hp = old.get("hyperparams") or {}
    changed = changed_hyperparams(old_hp, hp)
    if changed:
        k = changed[0]
        raise UserError(f"cannot resume '{run_dir}': hyperparameter '{k}' was "
                        f"{old_hp.get(k)!r}, now {hp.get(k)!r}; resume with the same "
                        f"settings or use force", settings=["force"])
    target = rounded_budget(algo, hp, spec.timesteps)
    done = int(old.get("steps_done") or 0)
    if old.get("status") == "complete" and spec.timesteps <= done <= target:
        return True
    if done > target:
        raise UserError(f"cannot resume '{run_dir}' to {spec.timesteps} steps: it already has "
                        f"{done}; pass timesteps >= {done}", settings=["timesteps"])
    if not RunFolder(run_dir).has_checkpoint():
        raise UserError(f"cannot resume '{run_dir}': it stopped ({old.get('status')}) at {done} steps before "
                        f"its first checkpoint (taken every {old.get('checkpoint_freq')} steps and every "
                        f"{old.get('checkpoint_minutes', '?')} min); force starts it again from step 0",
                        settings=["force"])
    return False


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
