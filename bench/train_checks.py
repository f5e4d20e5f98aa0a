"""What :func:`bench.train.train` checks before it builds anything, and its run folder's
preparation and clean-up: the spec's names, budgets and ranges, a folder that exists
(``--resume`` / ``--force``, what the message advises), whether an old run can be resumed to this
spec, and the folders a failed build made, removed again.  Split from bench/train.py; every name
is importable from :mod:`bench.train` too.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

from bench.config import RunSpec, resolve_hyperparams
from bench.errors import UserError
from bench.io import read_json
from bench.registry import AlgoEntry, EnvEntry, get_algo, get_env

MANIFEST = "manifest.json"


def rounded_budget(algo: AlgoEntry, hp: dict[str, Any], timesteps: int) -> int:
    """The step count ``model.learn(timesteps)`` ends on: whole rollouts of
    ``n_steps * n_envs`` for on-policy algorithms, whole vector steps of ``n_envs`` otherwise."""
    chunk = int(hp["n_envs"]) * (int(hp.get("n_steps") or 1) if algo.kind == "on_policy" else 1)
    return math.ceil(timesteps / chunk) * chunk


def _check_spec(spec: RunSpec) -> tuple[EnvEntry, AlgoEntry, dict[str, Any]]:
    algo = get_algo(spec.algo)
    env = get_env(spec.env)
    algo.check_env(env)
    if not isinstance(spec.timesteps, int) or spec.timesteps <= 0:
        raise UserError(f"--timesteps must be a positive integer, got {spec.timesteps}")
    if spec.eval_freq is not None and spec.eval_freq < 0:
        raise UserError(f"--eval-freq must be >= 0 (0 disables evaluation), got {spec.eval_freq}")
    if spec.eval_episodes is not None and spec.eval_episodes <= 0:
        raise UserError(f"--eval-episodes must be positive, got {spec.eval_episodes}")
    if spec.checkpoint_freq is not None and spec.checkpoint_freq < 0:
        raise UserError(f"--checkpoint-freq must be >= 1 step (0 turns step checkpoints off), "
                        f"got {spec.checkpoint_freq}")
    if not (isinstance(spec.checkpoint_minutes, (int, float)) and 0 <= spec.checkpoint_minutes < math.inf):
        raise UserError(f"--checkpoint-minutes must be a finite number >= 0 (0 turns clock checkpoints off), "
                        f"got {spec.checkpoint_minutes}")
    if spec.seed < 0:
        raise UserError(f"--seed must be >= 0, got {spec.seed}")
    if not isinstance(spec.torch_threads, int) or spec.torch_threads < 1:
        raise UserError(f"--threads must be an integer >= 1 (torch threads of the run), got {spec.torch_threads}")
    hp = resolve_hyperparams(spec.algo, spec.env, spec.preset, spec.hyperparams_file, spec.overrides)
    if spec.tensorboard:
        _check_tensorboard()
    return env, algo, hp


def _prepare_run_dir(run_dir: Path, spec: RunSpec, algo: AlgoEntry,
                     hp: dict[str, Any]) -> tuple[dict[str, Any] | None, bool]:
    """Check the run folder against --resume/--force.

    Returns ``(old manifest or None, done)``; ``done`` means the run is already
    complete at the requested budget and there is nothing to do.  Writes nothing
    (``--force`` removes the old folder later, once the new run has been built).
    """
    manifest_path = run_dir / MANIFEST
    if not (run_dir.exists() and any(run_dir.iterdir())) or spec.force:
        return None, False
    if not spec.resume:
        raise _exists_error(run_dir)
    if not manifest_path.is_file():
        raise UserError(f"cannot resume: '{run_dir}' has no {MANIFEST}; use --force to start it again")
    try:
        old = read_json(manifest_path)
        if not isinstance(old, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as exc:
        raise UserError(f"cannot resume: {manifest_path} is unreadable ({exc}); use --force") from None
    return old, _check_resumable(old, spec, algo, hp, run_dir)


def _exists_error(run_dir: Path) -> UserError:
    """The one message for a run folder that exists without --resume/--force: it says
    what each of the two flags would do with this folder."""
    status, m = "", None
    if (run_dir / MANIFEST).is_file():
        try:
            m = read_json(run_dir / MANIFEST)
            status = f" (status {m.get('status')}, {m.get('steps_done')}/{m.get('timesteps')} steps)"
        except (OSError, ValueError, AttributeError):
            m, status = None, " (unreadable manifest)"
    force = "--force to delete it and start again from step 0"
    if not isinstance(m, dict):
        advice = f"pass {force} (--resume needs a readable manifest)"
    elif m.get("status") == "complete":
        advice = f"pass --resume with a larger --timesteps to extend it, or {force}"
    elif (run_dir / "checkpoints" / "model.zip").is_file():
        advice = f"pass --resume to continue it from its checkpoint at {m.get('checkpoint_steps')} steps, or {force}"
    else:
        advice = f"it has no checkpoint yet, so --resume cannot continue it; pass {force}"
    return UserError(f"run folder '{run_dir}' already exists{status}; {advice}")


def _check_resumable(old: dict[str, Any], spec: RunSpec, algo: AlgoEntry, hp: dict[str, Any],
                     run_dir: Path) -> bool:
    """Raise UserError unless ``old`` can be resumed to ``spec``; True when already done."""
    for key in ("env", "algo", "seed"):
        if old.get(key) != getattr(spec, key):
            raise UserError(f"cannot resume '{run_dir}': it was run with {key}={old.get(key)!r}, "
                            f"not {getattr(spec, key)!r}")
    old_hp = old.get("hyperparams") or {}
    changed = [k for k in sorted(set(hp) | set(old_hp)) if _jsonish(hp.get(k)) != _jsonish(old_hp.get(k))]
    if changed:
        k = changed[0]
        raise UserError(f"cannot resume '{run_dir}': hyperparameter '{k}' was "
                        f"{old_hp.get(k)!r}, now {hp.get(k)!r}; resume with the same "
                        f"settings or use --force")
    target = rounded_budget(algo, hp, spec.timesteps)
    done = int(old.get("steps_done") or 0)
    if old.get("status") == "complete" and spec.timesteps <= done <= target:
        return True
    if done > target:
        raise UserError(f"cannot resume '{run_dir}' to {spec.timesteps} steps: it already has "
                        f"{done}; pass --timesteps >= {done}")
    if not (run_dir / "checkpoints" / "model.zip").is_file():
        raise UserError(f"cannot resume '{run_dir}': it stopped ({old.get('status')}) at {done} steps before "
                        f"its first checkpoint (taken every {old.get('checkpoint_freq')} steps and every "
                        f"{old.get('checkpoint_minutes', '?')} min); --force starts it again from step 0")
    return False


def _jsonish(v: Any) -> Any:
    import json

    return json.loads(json.dumps(v, default=str))



def _check_tensorboard() -> None:
    """A one-line error when SB3's TensorBoard output cannot work."""
    import importlib.util

    if importlib.util.find_spec("tensorboard") is None:
        raise UserError("--tensorboard needs the tensorboard package; install it with "
                        "`pip install tensorboard` (or `pip install -e .[tensorboard]`)")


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
