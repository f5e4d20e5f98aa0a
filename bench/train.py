"""Train one (env, algo, seed) into a run folder; or several seeds in parallel.

The run folder layout and the manifest keys are documented in CONTRIBUTING.md.
A run is a self-contained unit: :func:`train` needs only a :class:`RunSpec`,
so a grid scheduler can run it on any machine and collect the folder.

:func:`train` is a short pipeline: check the spec (names, types, ranges) ->
prepare the run folder (resume / force / no-op) -> build envs and model (a
failure here leaves no new folder behind) -> ``model.learn`` with the callbacks of
:mod:`bench.callbacks` composed in a ``CallbackList`` -> final checkpoint, model and
manifest.

Resume semantics: checkpoints are taken at rollout boundaries (the start of a
rollout, after the previous update), so a resumed or extended run performs the
same updates at the same step counts as an uninterrupted one and ends on the
same ``steps_done``.  The environments restart their episodes on resume (their
internal state is not checkpointed), so trajectories after a resume are not
bit-identical to an uninterrupted run.  ``monitor.csv`` is cut back to the
episodes finished by the checkpoint, so no steps are counted twice.
"""

from __future__ import annotations

import errno
import os
import shutil
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from bench import __version__
from bench import backend as backends
from bench.callbacks import EVAL_COLUMNS, SUCCESS_COLUMN, Diverged, OnEval, OnEvalHook, PeriodicEvaluation, RolloutCheckpoint
from bench.config import RunSpec, resolve_with_sources
from bench.errors import BenchWarning, CommandFailed, UserError
from bench.io import atomic_path, atomic_write_json, ensure_writable_dir
from bench.paths import shown_path
from bench.preflight import check_spec as _check_spec, exists_error as _exists_error  # noqa: F401
from bench.provenance import command_line, git_commit, host_info, now_iso, package_versions
from bench.registry import AlgoEntry, EnvEntry
from bench.replay import REPLAY_BUFFER, load_replay_buffer, save_replay_buffer
from bench.runfolder import MODEL, VECNORMALIZE, RunFolder
from bench.train_checks import (_first_missing, _jsonish, _prepare_run_dir,  # noqa: F401
                                _remove_created, _remove_empty_parents, rounded_budget, wanted)
from bench.track import start_tracker
from bench.vecenv import make_eval_env, make_train_env, trim_monitors, wrap_normalize

__all__ = ["EVAL_COLUMNS", "Diverged", "OnEval", "TrainResult", "run_dir_for", "train", "rounded_budget"]

EVAL_SEED_OFFSET = 10_000
DEFAULT_CHECKPOINT_FREQ = 50_000  # steps between checkpoints when evaluation is off


@dataclass
class TrainResult:
    run_dir: Path
    manifest: dict[str, Any]
    evals: Any  # pandas.DataFrame with EVAL_COLUMNS (+ is_success where the env reports it)
    stopped: bool = False


def run_dir_for(spec: RunSpec) -> Path:
    return Path(spec.out) / spec.env / spec.algo / f"seed{spec.seed}"


# ------------------------------------------------------------------------------ train
def train(spec: RunSpec, *, run_dir: Path | None = None, on_eval: OnEval | None = None,
          extra_manifest: dict[str, Any] | None = None) -> TrainResult:
    """Train ``spec`` into its run folder and return the result.

    ``on_eval(timesteps, returns)`` is called after every evaluation; returning
    ``False`` stops training (status ``stopped``).  Raises :class:`UserError` for
    bad input (before anything is written) and :class:`Diverged` on NaN.
    """
    from bench.lock import discard, exclusive

    env_entry, algo_entry, hp = _check_spec(spec)
    run_dir = Path(run_dir) if run_dir is not None else run_dir_for(spec)
    created = _first_missing(run_dir.parent)  # the lock file (beside the run folder) may create parents
    lock = RunFolder(run_dir).lock
    with exclusive(lock, str(run_dir)):  # one writer per run folder, for the whole session
        try:
            return _train_locked(spec, run_dir, env_entry, algo_entry, hp, on_eval, extra_manifest)
        except OSError as exc:
            if exc.errno != errno.ENOSPC:
                raise
            raise CommandFailed(f"no space left on the device of '{run_dir}' (writing {exc.filename or 'a file'}); "
                            f"its manifest says failed at its last checkpoint: free some space and pass resume "
                            f"to continue it", settings=["resume"]) from None
        finally:
            if not run_dir.exists():  # nothing trained (a failed build): leave no folder behind
                discard(lock)
                if created is not None:
                    _remove_empty_parents(run_dir, created)


def _train_locked(spec: RunSpec, run_dir: Path, env_entry: EnvEntry, algo_entry: AlgoEntry, hp: dict[str, Any],
                  on_eval: OnEval | None, extra_manifest: dict[str, Any] | None) -> TrainResult:
    import pandas as pd
    import torch

    folder = RunFolder(run_dir)
    old, done = _prepare_run_dir(run_dir, spec, algo_entry, hp)
    if done:
        print(f"{run_dir}: already complete at {old['steps_done']} steps "
              f"(budget {spec.timesteps} in whole rollouts); nothing to do")
        evals = pd.read_csv(folder.eval_csv) if folder.eval_csv.is_file() else pd.DataFrame()
        return TrainResult(run_dir, old, evals)
    _warn_before_learning(algo_entry, hp, spec.timesteps)
    torch.set_num_threads(spec.torch_threads)

    eval_freq = env_entry.eval_freq if spec.eval_freq is None else spec.eval_freq
    eval_episodes = spec.eval_episodes or env_entry.eval_episodes
    checkpoint_freq = (eval_freq or DEFAULT_CHECKPOINT_FREQ) if spec.checkpoint_freq is None else spec.checkpoint_freq
    resume = old is not None
    start_steps = int(old["checkpoint_steps"]) if resume else 0
    ckpt = folder.checkpoints

    if spec.force and run_dir.exists():
        shutil.rmtree(run_dir)
    created = _first_missing(run_dir)
    ensure_writable_dir(run_dir)
    try:
        if resume:
            trim_monitors(run_dir, hp["n_envs"], start_steps)
        model, train_env, eval_env = _build(spec, env_entry, algo_entry, hp, run_dir, resume, start_steps)
    except BaseException as exc:
        if created is not None:
            _remove_created(run_dir, created)
        if isinstance(exc, (UserError, KeyboardInterrupt)):
            raise
        raise UserError(f"cannot build {spec.algo} on {spec.env}: {type(exc).__name__}: "
                        f"{' '.join(str(exc).split())}; fix the hyperparameters or the env") from exc

    manifest = _start_manifest(spec, algo_entry, hp, old, start_steps, eval_freq, eval_episodes,
                               checkpoint_freq, extra_manifest)
    session = {"started": now_iso(), "from_steps": start_steps, "to_steps": spec.timesteps}
    manifest["session"] = session  # the open session; a hard kill leaves it here for the next resume
    atomic_write_json(folder.manifest_path, manifest)
    wall0, wall_base = time.perf_counter(), float(manifest["wall_time_s"])

    def write_manifest(status: str, steps: int, **extra: Any) -> None:
        elapsed = time.perf_counter() - wall0
        manifest.update(status=status, steps_done=steps, **extra)
        manifest["wall_time_s"] = round(wall_base + elapsed, 3)
        n = steps - start_steps
        manifest["steps_per_s"] = round(n / elapsed, 2) if elapsed > 0 and n > 0 else None
        if status == "running":
            atomic_write_json(folder.manifest_path, manifest)
        else:
            _write_final_manifest(folder.manifest_path, manifest)

    def end_session(status: str, steps: int, **extra: Any) -> None:
        session.update(finished=now_iso(), status=status, steps=int(model.num_timesteps) - start_steps)
        manifest["sessions"] = [*manifest["sessions"], session]
        manifest.pop("session", None)
        write_manifest(status, steps, **extra)
        if tracker is not None:  # --track: the tracker's run ends with the session
            tracker.finish(folder.manifest_path, status)

    def checkpoint() -> None:
        steps = int(model.num_timesteps)
        with atomic_path(folder.checkpoint_model, suffix=".zip") as tmp:
            model.save(str(tmp))
        if model.get_vec_normalize_env() is not None:
            with atomic_path(ckpt / VECNORMALIZE) as tmp:
                model.get_vec_normalize_env().save(str(tmp))
        if algo_entry.kind == "off_policy":
            save_replay_buffer(model.replay_buffer, ckpt / REPLAY_BUFFER)
        write_manifest("running", steps, checkpoint_steps=steps)

    rows: list[dict] = []
    tracker = start_tracker(spec, run_dir, hp, manifest)  # --track (bench.track): None without it
    on_eval = tracker.after_eval(on_eval) if tracker is not None else on_eval
    hook = OnEvalHook(on_eval) if on_eval is not None else None
    try:  # from the manifest's first write on, an interrupt (Ctrl-C, SIGTERM) is recorded in it
        if resume and folder.eval_csv.is_file():
            prev = pd.read_csv(folder.eval_csv)
            rows = prev[prev["timesteps"] <= start_steps].to_dict("records")
        evaluation = PeriodicEvaluation(eval_env, run_dir, eval_freq, eval_episodes, spec.seed + EVAL_SEED_OFFSET,
                                        rows, callback_after_eval=hook)
        checkpoints = RolloutCheckpoint(checkpoint, checkpoint_freq, 60.0 * spec.checkpoint_minutes, start_steps)
        callbacks = _callback_list([evaluation, checkpoints])
        model.learn(total_timesteps=spec.timesteps - start_steps, callback=callbacks,
                    reset_num_timesteps=not resume, progress_bar=spec.progress)
        stopped = hook is not None and hook.stopped
        if not stopped and eval_freq and (not rows or rows[-1]["timesteps"] != model.num_timesteps):
            evaluation.evaluate()  # the final policy is always evaluated
    except Diverged as exc:
        end_session("failed", int(model.num_timesteps), error=f"diverged: {exc}")
        raise
    except ValueError as exc:
        if "nan" in str(exc).lower():
            end_session("failed", int(model.num_timesteps), error=f"diverged: {exc}")
            raise Diverged(str(exc)) from exc
        end_session("failed", int(manifest["checkpoint_steps"]), error=repr(exc))
        raise
    except BaseException as exc:
        status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
        end_session(status, int(manifest["checkpoint_steps"]), error=repr(exc))
        raise
    finally:
        train_env.close()
        eval_env.close()

    try:  # the final checkpoint and model (a full disk here must not leave the manifest `running`)
        checkpoint()
        for name in (MODEL, VECNORMALIZE):
            if (ckpt / name).is_file():
                with atomic_path(run_dir / name) as tmp:
                    shutil.copyfile(ckpt / name, tmp)
    except BaseException as exc:
        end_session("interrupted" if isinstance(exc, KeyboardInterrupt) else "failed",
                    int(manifest["checkpoint_steps"]), error=repr(exc))
        raise
    manifest.pop("error", None)
    end_session("stopped" if stopped else "complete", int(model.num_timesteps),
                finished=now_iso(), eval_time_s=round(evaluation.eval_time, 3))
    extra = [SUCCESS_COLUMN] if any(SUCCESS_COLUMN in r for r in rows) else []
    evals = pd.DataFrame(rows, columns=EVAL_COLUMNS + extra)
    return TrainResult(run_dir, dict(manifest), evals, stopped=stopped)


def _write_final_manifest(path: Path, manifest: dict[str, Any]) -> None:
    """The manifest of a session's end, atomically; on a full disk (no room for the temporary
    copy) written over the old file in place, padded with spaces to its size, when it fits in
    it: a run whose disk filled up then still says ``failed`` and why, not ``running``.  Hand-written:
    no library rewrites a file without allocating."""
    import json

    try:
        atomic_write_json(path, manifest)
        return
    except OSError as exc:
        if exc.errno != errno.ENOSPC or not path.is_file():
            raise
        size = path.stat().st_size
        for indent in (2, None):
            text = json.dumps(manifest, indent=indent, default=str).encode()
            if len(text) <= size:
                with open(path, "r+b") as fh:  # the file's own blocks: nothing new to allocate
                    fh.write(text + b" " * (size - len(text)))
                    fh.flush()
                    os.fsync(fh.fileno())
                return
        raise


def _start_manifest(spec: RunSpec, algo_entry: AlgoEntry, hp: dict[str, Any], old: dict[str, Any] | None,
                    start_steps: int, eval_freq: int, eval_episodes: int, checkpoint_freq: int,
                    extra_manifest: dict[str, Any] | None) -> dict[str, Any]:
    """The manifest a (new or resumed) session starts with (keys: CONTRIBUTING.md)."""
    resume = old is not None
    return {
        "schema": 1,
        "suite_version": __version__,
        "env": spec.env,
        "algo": spec.algo,
        "seed": spec.seed,
        "preset": spec.preset,
        "hyperparams_file": shown_path(spec.hyperparams_file) if spec.hyperparams_file else None,
        "overrides": spec.overrides,
        "hyperparams": _jsonish(hp),
        "hyperparams_sources": {k: where for k, (_v, where) in  # per key: class/suite default, preset, file, --set
                                resolve_with_sources(spec.algo, spec.env, spec.preset, spec.hyperparams_file,
                                                     spec.overrides).items()},
        "algo_class": backends.class_path(algo_entry, spec.backend), "backend": spec.backend,
        "timesteps": spec.timesteps,
        "steps_done": start_steps,
        "checkpoint_steps": start_steps,
        "eval_freq": eval_freq,
        "eval_episodes": eval_episodes,
        "eval_seed": spec.seed + EVAL_SEED_OFFSET,
        "deterministic_eval": True,
        "checkpoint_freq": checkpoint_freq,
        "checkpoint_minutes": spec.checkpoint_minutes,
        "torch_threads": spec.torch_threads,
        "status": "running",
        "versions": {**package_versions(), **backends.versions(spec.backend)},
        "git_commit": git_commit(),
        "host": host_info(),
        "command": command_line(),
        "started": old["started"] if resume else now_iso(),
        "finished": None,
        "wall_time_s": float(old.get("wall_time_s") or 0.0) if resume else 0.0,
        "steps_per_s": None,
        "sessions": _closed_sessions(old) if resume else [],
        **(extra_manifest or {}),
    }


def _closed_sessions(old: dict[str, Any]) -> list[dict[str, Any]]:
    """The old manifest's sessions, plus its open one when the process was killed hard
    (SIGKILL, power loss: no chance to close it), marked ``killed`` at its last checkpoint."""
    sessions = list(old.get("sessions") or [])
    open_session = old.get("session")
    if isinstance(open_session, dict):
        done = int(old.get("checkpoint_steps") or 0) - int(open_session.get("from_steps") or 0)
        sessions.append({**open_session, "finished": None, "status": "killed", "steps": max(done, 0),
                         "note": "process ended without closing its session; kept up to its last checkpoint"})
    return sessions


def _callback_list(callbacks: list):
    from stable_baselines3.common.callbacks import CallbackList

    return CallbackList(callbacks)


def _warn_before_learning(algo: AlgoEntry, hp: dict[str, Any], timesteps: int) -> None:
    """Say so when an off-policy budget ends before ``learning_starts`` (no gradient step)."""
    starts = hp.get("learning_starts")
    if algo.kind == "off_policy" and isinstance(starts, int) and timesteps <= starts:
        import warnings

        warnings.warn(f"--timesteps {timesteps} <= learning_starts {starts}: {algo.name} will make no "
                      f"gradient step (lower learning_starts with --set or raise --timesteps)",
                      BenchWarning, stacklevel=3)


def _build(spec: RunSpec, env_entry: EnvEntry, algo_entry: AlgoEntry, hp: dict[str, Any], run_dir: Path,
           resume: bool, start_steps: int):
    """Training env, evaluation env and model (loaded from the checkpoint on resume)."""
    ckpt = RunFolder(run_dir).checkpoints
    cls = backends.model_class(algo_entry, spec.backend)
    train_env = make_train_env(env_entry, algo_entry, hp, run_dir, resume)
    with _checkpoint_file(run_dir, ckpt / VECNORMALIZE, active=resume):
        train_env = wrap_normalize(train_env, hp, ckpt / VECNORMALIZE if resume else None, training=True)
    eval_env = wrap_normalize(make_eval_env(env_entry, algo_entry, hp), hp, None, training=False)
    action_dim = int(np.prod(train_env.action_space.shape)) if train_env.action_space.shape else None
    kwargs = backends.model_kwargs(algo_entry, hp, spec.backend, action_dim)
    if spec.tensorboard:
        kwargs["tensorboard_log"] = _tensorboard_dir(run_dir)
    if resume:
        with _checkpoint_file(run_dir, ckpt / MODEL):
            model = cls.load(str(ckpt / MODEL), env=train_env, device="cpu",
                             tensorboard_log=kwargs.get("tensorboard_log"))
        model.set_random_seed(spec.seed + start_steps)
        if algo_entry.kind == "off_policy" and (ckpt / REPLAY_BUFFER).is_file():
            with _checkpoint_file(run_dir, ckpt / REPLAY_BUFFER):
                load_replay_buffer(model.replay_buffer, ckpt / REPLAY_BUFFER)
        elif algo_entry.kind == "off_policy" and (ckpt / "replay_buffer.pkl").is_file():
            with _checkpoint_file(run_dir, ckpt / "replay_buffer.pkl"):  # run folders written before the .npz
                model.load_replay_buffer(str(ckpt / "replay_buffer.pkl"))
        if "action_noise" in kwargs:
            model.action_noise = kwargs["action_noise"]
    else:
        model = cls(hp["policy"], train_env, seed=spec.seed, device="cpu", verbose=0, **kwargs)
    return model, train_env, eval_env


@contextmanager
def _checkpoint_file(run_dir: Path, path: Path, active: bool = True) -> Iterator[None]:
    """A checkpoint file that does not load is a corrupt checkpoint, not bad hyperparameters."""
    try:
        yield
    except Exception as exc:  # noqa: BLE001 - zipfile, pickle, numpy, torch: each fails its own way
        if not active or isinstance(exc, UserError):
            raise
        raise UserError(f"cannot continue '{run_dir}': its checkpoint {path.relative_to(run_dir)} does not load "
                        f"({type(exc).__name__}: {' '.join(str(exc).split())[:160]}), so the checkpoint is corrupt; "
                        f"pass force instead of resume to start the run again from step 0",
                        settings=["force", "resume"]) from None


def _tensorboard_dir(run_dir: Path) -> str:
    """``<run>/tensorboard`` for SB3's ``tensorboard_log`` (``tensorboard --logdir <out>`` shows every run)."""
    return str(run_dir / "tensorboard")

