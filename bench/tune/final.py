"""Paper 001's final test, on several fresh seeds: retrain the best configuration, test it (Table 2).

The best trial's objective is the maximum over the study's trials of a noisy
score, so it is optimistically biased (best-of-N); retraining the best
configuration on fresh seeds (never the tuning seeds) and testing it gives an
unbiased estimate of what the configuration does, with its spread over seeds.
The result is stored in the study (user attribute ``final_test``) so that
per-env tables can be rebuilt from the storage alone.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bench.config import RunSpec
from bench.io import atomic_write_csv
from bench.paths import shown_path

FINAL_ATTR = "final_test"
DEFAULT_FINAL_SEEDS = 3


def fresh_seeds(tuning_seeds: list[int], n: int) -> list[int]:
    """``n`` seeds after the tuning seeds (e.g. tuning 0, 1 -> 2, 3, 4)."""
    start = max(tuning_seeds) + 1
    return list(range(start, start + n))


def final_key(study, best_file: Path, timesteps: int) -> dict[str, Any]:
    """What a final run folder must have been trained for to be resumed or reused: the study,
    the best trial's number, the best file's hyperparameters (sha256 of their sorted JSON) and
    the budget."""
    import json

    import yaml

    from bench.tune.study import best_trial

    best = best_trial(study)
    hp = (yaml.safe_load(Path(best_file).read_text()) or {}).get("hyperparams")
    digest = hashlib.sha256(json.dumps(hp, sort_keys=True, default=str).encode()).hexdigest()
    return {"study": study.study_name, "best_trial": None if best is None else best.number,
            "hyperparams_sha256": digest, "timesteps": int(timesteps)}


def _reusable(spec: RunSpec, run_dir: Path, key: dict[str, Any]) -> bool:
    """True when ``run_dir`` was trained for this ``key`` and the run folder's rule continues it for
    ``spec`` (:meth:`bench.runfolder.RunFolder.decide`, ``restart="any"``): complete at the budget,
    or resumable from its checkpoint, with the same hyperparameters.  Anything else is retrained
    from step 0: a final folder is the study's own derived run, and ``bench tune`` has no --force."""
    from bench.preflight import check_spec
    from bench.runfolder import ManifestError, RunFolder
    from bench.train import wanted

    folder = RunFolder(run_dir)
    try:
        if (folder.read_manifest().get("tune") or {}).get("final_key") != key:
            return False
    except ManifestError:
        return False
    _, algo, hp = check_spec(spec)
    return folder.decide(wanted(spec, algo, hp), resume=True, restart="any").action in ("done", "resume")


def final_seed(spec: RunSpec, run_dir: str, extra: dict[str, Any], episodes: int) -> str:
    """One final seed (in a worker process): train or resume ``spec`` into ``run_dir``, then its
    test episodes into ``test_episodes.csv`` unless a complete run already has them."""
    from bench.grid.cell import evaluate_cell
    from bench.grid.state import evaluated_episodes
    from bench.train import train

    result = train(spec, run_dir=Path(run_dir), extra_manifest=extra)
    if result.manifest.get("status") != "complete":
        raise RuntimeError(f"{run_dir} ended {result.manifest.get('status')} at "
                           f"{result.manifest.get('steps_done')} steps")
    if evaluated_episodes(run_dir) != episodes:
        evaluate_cell(Path(run_dir), episodes, spec.out)
    return run_dir


def final_jobs(study, best_file: Path, out: Path, timesteps: int, seeds: list[int], episodes: int) -> list:
    """One :class:`bench.procs.Job` per seed, running :func:`final_seed` (resume or retrain, as
    :func:`_reusable` decides from the folder's manifest)."""
    from bench.procs import Job
    from bench.tune.study import study_backend

    a = study.user_attrs
    key = final_key(study, best_file, timesteps)
    extra = {"tune": {"study": study.study_name, "final": True, "final_key": key}}
    # at the study's budget, evaluate where its trials did; at another, the env's default interval
    # (a tenth of a 100k trial budget is 100 evaluations of a 1M retraining)
    eval_freq = a.get("eval_freq") if int(timesteps) == int(a.get("timesteps") or -1) else None
    jobs = []
    for seed in seeds:
        run_dir = Path(out) / a["env"] / a["algo"] / f"tune-{study.study_name}" / "final" / f"seed{seed}"
        spec = RunSpec(env=a["env"], algo=a["algo"], seed=seed, timesteps=timesteps,
                       preset=a.get("preset", "tuned"), hyperparams_file=best_file, out=out,
                       eval_freq=eval_freq, eval_episodes=a.get("eval_episodes"), progress=False, torch_threads=1,
                       backend=study_backend(study))
        reuse = _reusable(spec, run_dir, key)
        spec = replace(spec, resume=reuse, force=not reuse)
        jobs.append(Job(seed, "bench.tune.final:final_seed", (spec, str(run_dir), extra, episodes)))
    return jobs


def final_test(study, best_file: Path, out: Path, timesteps: int, seeds: list[int], episodes: int,
               report_folder: Path, workers: int = 1):
    """Train the best file for ``timesteps`` on each of ``seeds`` (``workers`` processes at a
    time, one torch thread each), run ``episodes`` deterministic test episodes of each final
    model, write ``test_rewards.csv`` and record the summary in the study. Returns the episodes table.

    Rerunning is cheap and safe: a final run trained for the same study, best trial, best file
    and budget is reused when complete (its ``test_episodes.csv`` too) and resumed from its
    checkpoint when interrupted, as the run folder's rule decides (:func:`_reusable`); one trained
    for anything else is retrained from step 0.  A seed
    that fails (its worker died, it diverged) fails the command after the others have finished.
    """
    import pandas as pd

    from bench.errors import UserError
    from bench.procs import run_jobs
    from bench.grid.state import TEST_EPISODES

    a = study.user_attrs
    jobs = final_jobs(study, best_file, out, timesteps, seeds, episodes)
    failed: dict[int, str] = {}

    def done(job, ok, payload):
        if not ok:
            failed[job.key] = payload
        print(f"final test seed {job.key}: {'ok' if ok else 'FAILED ' + payload}", flush=True)

    if workers <= 1:  # in this process, one seed after the other
        for job in jobs:
            try:
                done(job, True, final_seed(*job.args))
            except UserError as exc:
                done(job, False, f"error: {exc}")
            except Exception as exc:  # noqa: BLE001 - reported per seed, the others go on
                done(job, False, f"{type(exc).__name__}: {exc}")
    else:
        run_jobs(jobs, min(workers, len(jobs)), done)
    if failed:
        raise UserError("final test: " + "; ".join(f"seed {s} failed ({e})" for s, e in sorted(failed.items()))
                        + "; rerun the same command to retry them (finished seeds are kept)")
    frames = []
    for job in jobs:
        df = pd.read_csv(Path(job.args[1]) / TEST_EPISODES)[["episode", "return", "length"]]
        df.insert(0, "seed", job.key)
        df["run_dir"] = shown_path(job.args[1], job.args[0].out)
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    df.insert(0, "algo", a["algo"])
    df.insert(1, "env", a["env"])
    atomic_write_csv(report_folder / "test_rewards.csv", df)
    study.set_user_attr(FINAL_ATTR, summary(df, timesteps, episodes))
    return df


def summary(df, timesteps: int, episodes: int) -> dict[str, Any]:
    """What the study records: per-seed mean test returns, their mean and sample std (ddof=1)."""
    per_seed = df.groupby("seed")["return"].mean()
    means = [round(float(v), 6) for v in per_seed]
    return {"seeds": [int(s) for s in per_seed.index], "timesteps": int(timesteps), "episodes": int(episodes),
            "seed_means": means, "mean": round(float(np.mean(means)), 6),
            "std": round(float(np.std(means, ddof=1)), 6) if len(means) > 1 else None}


def describe_final(best_value: float, final: dict[str, Any]) -> str:
    """The summary sentence: best-of-N objective beside the retrained test mean and its spread."""
    n = len(final["seeds"])
    spread = (f" ± {final['std']:.4g} (sample std over {n} seeds, ddof=1; seed means "
              f"{min(final['seed_means']):.4g} to {max(final['seed_means']):.4g})" if n > 1 else
              " (one seed: no spread)")
    return (f"best trial's tuning objective {best_value:.4g} vs retrained test mean {final['mean']:.4g}{spread}, "
            f"{final['episodes']} test episodes per seed on fresh seeds {final['seeds']} at {final['timesteps']} "
            f"steps. The tuning objective of the best of N trials is optimistically biased (it is the maximum of "
            f"N noisy scores, and it selected the configuration), so the retrained test mean is the estimate to "
            f"quote.")
