"""Test episodes from run folders -> a tidy episodes table -> reward tables.

``bench evaluate`` loads every final model under a folder, runs N test
episodes per model with fixed seeds (episode i is reset with seed
``TEST_SEED_BASE + i`` for every model, so all algorithms face the same start
states), in ``workers`` spawn processes (:func:`bench.procs.run_jobs`, one torch thread each), and
writes:

* ``episodes.csv``: one row per test episode (env, algo, seed, run_dir, episode,
  return, length, ``distance`` = the env's ``info[EnvEntry.distance_key]`` at the end
  minus at reset (NaN / absent when the env exposes none, e.g. BipedalWalker), and
  ``is_success`` plus task parameters where the env reports them);
* ``test_rewards_<env>.{csv,md,tex}``: paper 001's Table 2, rows Test-1..Test-N and
  Mean, one column per algorithm (the mean over seeds of test i when an algorithm
  has several seeds);
* ``aggregate.{csv,md,tex}``: env x algo mean, std over episodes and std of the
  per-seed means (both ``ddof=1``, :data:`bench.tables.STD_DDOF`, named in the header), seeds,
  episodes, mean length, mean forward distance (and success rate where known);
* ``budget.{csv,md}``: what each (env, algo)'s training budget means
  (:func:`bench.tables.budget_table`: policy updates for on-policy, steps before learning starts
  and gradient steps for off-policy);
* ``success_by_<param>.{csv,md}`` for a ``--sweep``;
* ``skipped.{csv,md}``: runs that could not be evaluated, with the reason.

A bad run folder never aborts the evaluation: it is skipped with its reason, and a run
is in either ``episodes.csv`` or ``skipped.csv``, never both.  The table set is written
into a staging folder of its own and swapped in (:func:`bench.tables.staged`) under the output
folder's lock (:func:`bench.lock.exclusive`: a second ``bench evaluate --out`` on the same folder
stops at once, naming the first), so a killed evaluation never leaves a new ``episodes.csv``
beside old aggregates.  The tables themselves are
:mod:`bench.tables`.
"""

from __future__ import annotations

import errno
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import CommandFailed, UserError, disk_error_line
from bench.io import ensure_writable_dir
from bench.lock import FOLDER_LOCK, exclusive
from bench.paths import shown_path
from bench.rollout import rollout
from bench.runfolder import MANIFEST, RunFolder, find_runs  # noqa: F401 - find_runs: public here too
from bench.sweep import MAX_SWEEP_VALUES, check_sweep, parse_sweep  # noqa: F401 - public here too
from bench.tables import TEST_SEED_BASE, budget_table, staged, write_tables

FIXED_COLUMNS = ["env", "algo", "seed", "run_dir", "episode", "return", "length", "distance"]
EVALUATE_JOB = "bench.evaluate:_evaluate_one"
"""What a worker of :func:`bench.procs.run_jobs` calls for one run folder (``module:function``)."""
COUNTED_STATUSES = ("complete", "stopped")
"""Run statuses whose final model counts, in ``bench evaluate`` and ``bench report`` alike:
``complete`` (trained to its budget) and ``stopped`` (ended on purpose by a stop hook, with a
final model; the report flags it with its steps).  ``running``, ``interrupted`` and
``failed`` runs do not count."""


# ----------------------------------------------------------------------------- runs
@dataclass
class LoadedRun:
    run_dir: Path
    manifest: dict[str, Any]
    model: Any
    vecnormalize: Any = None  # the run's VecNormalize statistics (unpickled, no venv), if any

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        return obs if self.vecnormalize is None else self.vecnormalize.normalize_obs(obs)


def read_manifest(run_dir: Path) -> dict[str, Any]:
    """The run's manifest, checked for what evaluation needs; ValueError with the reason if not."""
    from bench.registry import get_algo, get_env

    manifest = RunFolder(run_dir).read_manifest()  # ManifestError (a ValueError): missing, unreadable, no object
    for key in ("env", "algo", "seed"):
        if key not in manifest:
            raise ValueError(f"{MANIFEST} lacks '{key}'")
    hp = manifest.get("hyperparams", {})
    if hp is None:
        raise ValueError(f"{MANIFEST} has \"hyperparams\": null (expected the resolved hyperparameters)")
    if not isinstance(hp, dict):
        raise ValueError(f"{MANIFEST} hyperparams is not a mapping ({type(hp).__name__})")
    if manifest.get("status") not in COUNTED_STATUSES:
        raise ValueError(f"run status is '{manifest.get('status')}' (not {' or '.join(COUNTED_STATUSES)}); "
                         f"finish it with `bench train --resume`")
    for lookup, key in ((get_env, "env"), (get_algo, "algo")):
        try:
            lookup(str(manifest[key]))
        except UserError as exc:
            raise ValueError(str(exc)) from None
    return manifest


def load_run(run_dir: Path) -> LoadedRun:
    """Load a finished run's final model; raise ValueError with a reason if not usable."""
    import pickle

    from bench.backend import manifest_class

    run_dir = Path(run_dir)
    folder = RunFolder(run_dir)
    manifest = read_manifest(run_dir)
    if not folder.model.is_file():
        raise ValueError("no final model.zip")
    cls = manifest_class(manifest)  # the class of the backend the run was trained with (bench.backend)
    try:
        model = cls.load(str(folder.model), device="cpu")
    except Exception as exc:  # noqa: BLE001 - a corrupt zip is a reason to skip, not to stop
        raise ValueError(f"model.zip does not load ({type(exc).__name__}: {exc})") from None
    loaded = LoadedRun(run_dir, manifest, model)
    vn = folder.vecnormalize
    if (manifest.get("hyperparams") or {}).get("normalize"):
        if not vn.is_file():
            raise ValueError("the run normalised observations but vecnormalize.pkl is missing")
        try:
            with open(vn, "rb") as fh:
                loaded.vecnormalize = pickle.load(fh)
        except Exception as exc:  # noqa: BLE001 - truncated or foreign pickle: skip the run
            raise ValueError(f"vecnormalize.pkl does not load ({type(exc).__name__}: {exc})") from None
        if not hasattr(loaded.vecnormalize, "normalize_obs"):
            raise ValueError(f"vecnormalize.pkl holds a {type(loaded.vecnormalize).__name__}, not VecNormalize")
    return loaded


# ------------------------------------------------------------------------- episodes
def _position(info: dict, key: str | None) -> float:
    if key is None or key not in info:
        return float("nan")
    return float(np.asarray(info[key], dtype=float).ravel()[0])


def run_episodes(run: LoadedRun, episodes: int, options: dict[str, Any] | None = None,
                 seed_base: int = TEST_SEED_BASE, env=None) -> list[dict[str, Any]]:
    """Roll out ``episodes`` deterministic test episodes (:func:`bench.rollout.rollout`, episode i
    reset with ``seed_base + i``); one dict per episode.

    ``distance``: ``info[distance_key]`` of the last step minus that of ``reset`` (absent
    when the env entry names no distance key, NaN when the env does not report it).
    """
    from bench.registry import get_algo, get_env

    entry = get_env(run.manifest["env"])
    own_env = env is None
    if env is None:  # the algorithm's own wrapper, rebuilt from the manifest (CTO-RL's imitation wrapper)
        env = get_algo(run.manifest["algo"]).wrap_env(entry.make(), run.manifest.get("hyperparams") or {},
                                                      entry, training=False)
    rows = []
    try:
        for i in range(episodes):
            ep = rollout(run.model, env, seed_base + i, options, normalize=run.normalize)
            first_info, info = ep.reset_info, ep.info
            row: dict[str, Any] = {"episode": i, "return": ep.ret, "length": ep.length}
            if entry.distance_key is not None:
                row["distance"] = _position(info, entry.distance_key) - _position(first_info, entry.distance_key)
            if ep.is_success is not None:
                row["is_success"] = ep.is_success
            for name in entry.task_params:
                if name in info:
                    row[name] = float(info[name])
            for name in options or {}:
                value = info.get(name, first_info.get(name))
                if value is None:
                    raise ValueError(f"the env does not report '{name}' in info, so it cannot be swept")
                row[name] = float(value)
            rows.append(row)
    finally:
        if own_env:
            env.close()
    return rows


def evaluate_model_dir(run_dir: Path, episodes: int, seed_base: int = TEST_SEED_BASE):
    """Test episodes of one run folder's final model (DataFrame: episode, return, length, ...)."""
    import pandas as pd

    return pd.DataFrame(run_episodes(load_run(run_dir), episodes, seed_base=seed_base))


# ------------------------------------------------------------------------ evaluation
@dataclass
class EvalOutput:
    episodes: Any  # DataFrame
    skipped: list[tuple[str, str]] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    budget: Any = None  # DataFrame of budget_table


def _evaluate_one(run_dir: str, episodes: int, swept, seed_base: int, skip_reason: str | None,
                  shown: str | None = None) -> dict:
    """One run folder -> ``{"rows": [...]}`` or ``{"reason": ...}``: all of its episodes or none.
    ``shown``: the ``run_dir`` its rows record (relative to the runs root, :mod:`bench.paths`).
    A full disk is no reason to skip a run: it is raised (the evaluation stops, saying so)."""
    shown = run_dir if shown is None else shown
    out: dict[str, Any] = {"run_dir": shown, "rows": [], "reason": None, "manifest": None}
    try:
        manifest = read_manifest(Path(run_dir))
        out["manifest"] = {k: manifest.get(k) for k in ("env", "algo", "seed", "timesteps", "steps_done",
                                                        "hyperparams")}
        if skip_reason:
            raise ValueError(skip_reason)
        run = load_run(Path(run_dir))
        rows = []
        for options in ([{swept[0]: v} for v in swept[1]] if swept else [None]):
            for r in run_episodes(run, episodes, options=options, seed_base=seed_base):
                rows.append({"env": manifest["env"], "algo": manifest["algo"], "seed": manifest["seed"],
                             "run_dir": shown, **r})
        out["rows"] = rows
    except Exception as exc:  # noqa: BLE001 - one bad run folder never stops the evaluation
        if disk_error_line(exc) is not None:
            raise
        msg = str(exc) if isinstance(exc, (ValueError, UserError)) else f"{type(exc).__name__}: {exc}"
        out["reason"] = " ".join(msg.split()) or type(exc).__name__
        out["rows"] = []
    return out


def _describe(res: dict) -> str:
    if res["reason"]:
        return f"skipped {res['run_dir']}: {res['reason']}"
    rets = [r["return"] for r in res["rows"]]
    return f"evaluated {res['run_dir']}: {len(rets)} episodes, mean return {np.mean(rets):.1f}"


def evaluate_runs(runs: Path, episodes: int, out: Path, sweep: str | None = None,
                  seed_base: int = TEST_SEED_BASE, progress: bool = True, workers: int = 1) -> EvalOutput:
    """Evaluate every run under ``runs`` in ``workers`` processes (:func:`bench.procs.run_jobs`; one
    worker: in this process) and swap the tables into ``out``.

    ``progress``: one line per run, and a live status line on a terminal (:class:`bench.progress.Progress`);
    False: silent.
    Bad input (no run folder, a file as ``runs``, a bad sweep, ``episodes`` or ``workers``
    below 1) raises :class:`UserError` before anything is written.
    """
    if episodes <= 0:
        raise UserError(f"episodes must be positive, got {episodes}", settings=["episodes"])
    if workers < 1:
        raise UserError(f"workers must be at least 1, got {workers}", settings=["workers"])
    swept = parse_sweep(sweep)
    run_dirs = find_runs(runs)
    if not run_dirs:
        raise UserError(f"no run folders (no {MANIFEST}) under '{runs}'; point runs at the folder "
                        f"`bench train --out` wrote", settings=["runs"])
    envs_of = {}
    for d in run_dirs:
        try:
            envs_of[d] = str(read_manifest(d)["env"])
        except ValueError:
            pass
    sweep_skips = check_sweep(swept, envs_of.values()) if swept else {}
    out = Path(out)
    ensure_writable_dir(out)
    with exclusive(out / FOLDER_LOCK, str(out)):  # one writer of this table set, for the whole evaluation
        return _evaluate_locked(run_dirs, episodes, out, swept, seed_base, sweep_skips, envs_of, progress, workers,
                                Path(runs))


@contextmanager
def _one_torch_thread(here: bool):
    """``here``: the runs are evaluated in this process, with one torch thread as in the workers
    (the same float results whatever ``--workers``); the caller's setting comes back after."""
    if not here:
        yield
        return
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def _worker_failure(shown: str, payload: str) -> dict:
    """A run whose worker ended without its result: a full disk (``error: ...`` from
    :func:`bench.errors.failure_line`) stops the evaluation in one line; a dead worker skips its run."""
    if payload.startswith("error: "):
        raise CommandFailed(f"evaluating {shown}: {payload[len('error: '):]}")
    reason = f"evaluation {payload}" if payload.startswith("worker ") else f"evaluation worker failed ({payload})"
    return {"run_dir": shown, "rows": [], "manifest": None, "reason": reason}


def _evaluate_locked(run_dirs, episodes, out, swept, seed_base, sweep_skips, envs_of, progress, workers, root):
    import pandas as pd

    from bench.procs import Job, run_jobs
    from bench.progress import Progress

    jobs = [Job(i, EVALUATE_JOB, (str(d), episodes, swept, seed_base, sweep_skips.get(envs_of.get(d, "")),
                                  shown_path(d, root))) for i, d in enumerate(run_dirs)]
    workers = min(workers, len(jobs))
    results: list[dict] = [{}] * len(jobs)
    running: set[int] = set()
    with Progress(len(jobs), unit="runs", quiet=not progress) as bar:
        def started(job: Job) -> None:
            running.add(job.key)
            bar.update(running=len(running))

        def done(job: Job, ok: bool, payload) -> None:
            running.discard(job.key)
            bar.update(running=len(running))
            res = results[job.key] = payload if ok else _worker_failure(job.args[-1], payload)
            bar.finish(_describe(res), failed=bool(res["reason"]))

        with _one_torch_thread(here=workers == 1):  # Ctrl-C, SIGTERM: the runner stops its workers
            run_jobs(jobs, workers, done, on_start=started, in_process=True, reuse=True)  # a worker: run after run

    rows = [r for res in results for r in res["rows"]]
    skipped = [(res["run_dir"], res["reason"]) for res in results if res["reason"]]
    manifests = [res["manifest"] for res in results if not res["reason"] and res["manifest"]]
    df = pd.DataFrame(rows)
    if df.empty:
        df = pd.DataFrame(columns=FIXED_COLUMNS)
    budget = budget_table(manifests)
    try:
        with staged(out) as staging:
            names = [p.name for p in write_tables(df, staging, skipped, sweep_param=swept[0] if swept else None,
                                                  budget=budget, seed_base=seed_base)]
    except OSError as exc:
        if exc.errno != errno.ENOSPC:
            raise
        raise CommandFailed(f"no space left on the device of '{out}' while writing the tables; the previous tables "
                        f"there are untouched: free some space and run bench evaluate again") from None
    return EvalOutput(df, skipped, [out / n for n in names], budget)
