"""``bench export --run RUN --format hub --out DIR``: a run folder as the Hugging Face Hub repository
that SB3's own tools publish, ready for ``huggingface_hub``'s ``upload_folder`` (the push is the user's).

The files and their names mirror what rl-zoo3's ``push_to_hub`` (``package_to_hub``) and
huggingface_sb3's ``package_to_hub`` put in the folder they upload, so rl-zoo3's ``load_from_hub``
reads the repository back into its log layout and ``enjoy`` plays it::

    <out>/
      <algo>-<env>.zip         the run's model.zip (huggingface_sb3's ModelName: zoo algo, env with / -> -)
      <algo>-<env>/            the same zip unpacked (both push_to_hub write it)
      config.json              the zip's ``data`` (SB3's saved constructor attributes) + system_info
                               (the training machine's, read from the zip's system_info.txt)
      config.yml, args.yml     the hyperparameters as an rl-zoo3 entry and its arguments (bench.export)
      env_kwargs.yml           the env's make kwargs
      vec_normalize.pkl        the run's VecNormalize statistics (runs that normalise; the hub's name)
      train_eval_metrics.zip   evaluations.npz (rl-zoo3's EvalCallback arrays, from eval.csv), eval.csv,
                               the Monitor files as <i>.monitor.csv
      results.json             mean_reward, std_reward, is_deterministic, n_eval_episodes, eval_datetime
                               of the run's test episodes (test_episodes.csv)
      replay.mp4               a clip bench record wrote into <run>/videos/ (when it has one)
      README.md                model card: YAML metadata (library, tags, model-index with mean_reward
                               "mean +/- std"), evaluation, budget, hyperparameters with their sources
      the manifest, test_episodes.csv    the run's own records (bench.runfolder's MANIFEST, TEST_EPISODES), unchanged

``std_reward`` is the population std (ddof=0), as SB3's ``evaluate_policy`` gives it to push_to_hub,
so the number compares with the other models on the Hub; the card gives the ddof=1 one beside it.
The folder is built beside ``--out`` and renamed into place: an interrupted export leaves no half
repository for an upload to publish.
"""

from __future__ import annotations

import datetime
import io
import json
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any

import yaml

from bench.errors import UserError
from bench.export import (card_metadata, finished_manifest, hyperparameter_lines, register_module, zoo_algo,
                          zoo_args, zoo_config)
from bench.io import atomic_write_json, atomic_write_text
from bench.runfolder import EVAL_CSV, MANIFEST, TEST_EPISODES, RunFolder

__all__ = ["hub_model_name", "hub_results", "zip_config", "hub_card", "export_hub"]

VECNORMALIZE = "vec_normalize.pkl"  # the Hub's name (both push_to_hub); rl-zoo3's load_from_hub renames it
REPLAY = "replay.mp4"


def hub_model_name(algo: str, env: str) -> str:
    """huggingface_sb3's ``ModelName(algo, EnvironmentName(env))``: ``<algo>-<env>``, a ``/`` of the
    env id as ``-`` and a ``module:`` prefix dropped; the repository's default name too."""
    return f"{algo}-{env.split(':')[-1].replace('/', '-')}"


def hub_results(run_dir: Path, manifest: dict[str, Any]) -> dict[str, Any]:
    """results.json from the run's test episodes: the keys push_to_hub writes, std with ddof=0."""
    import numpy as np
    import pandas as pd

    path = RunFolder(run_dir).test_episodes
    hint = "bench grid tests the cells it trains (test_episodes.csv), bench tune --final-test its final runs"
    if not path.is_file():
        raise UserError(f"run '{run_dir}' has no test episodes (test_episodes.csv), whose mean and std the Hub "
                        f"metric reports; {hint}")
    df = pd.read_csv(path)
    ours = df[["env", "algo", "seed"]].drop_duplicates().values.tolist() if set(df) >= {"env", "algo", "seed"} else []
    if df.empty or "return" not in df or ours != [[manifest["env"], manifest["algo"], manifest["seed"]]]:
        raise UserError(f"'{path}' holds no test episodes of this run ({manifest['env']} {manifest['algo']} seed "
                        f"{manifest['seed']}); test the run again ({hint})")
    returns = df["return"].to_numpy(dtype=float)
    return {"mean_reward": float(np.mean(returns)), "std_reward": float(np.std(returns)),
            "is_deterministic": True, "n_eval_episodes": int(len(returns)),
            "eval_datetime": datetime.datetime.now().isoformat(),
            "std_reward_ddof1": float(np.std(returns, ddof=1)) if len(returns) > 1 else None,
            "episodes_file": path.name}


def zip_config(model_zip: Path) -> dict[str, Any]:
    """config.json as huggingface_sb3 writes it: the model zip's ``data`` JSON with ``system_info``
    added, here the ``- key: value`` lines SB3 saved into the zip on the training machine."""
    with zipfile.ZipFile(model_zip) as z:
        data = json.loads(z.read("data"))
        names = z.namelist()
        text = z.read("system_info.txt").decode() if "system_info.txt" in names else ""
    info = dict(line[2:].split(": ", 1) for line in text.splitlines() if line.startswith("- ") and ": " in line)
    return {**data, "system_info": info}


def _evaluations_npz(eval_csv: Path) -> bytes | None:
    """rl-zoo3's evaluations.npz (timesteps, results and ep_lengths, one row per evaluation) from
    eval.csv; None when its evaluations hold different numbers of episodes."""
    import numpy as np
    import pandas as pd

    df = pd.read_csv(eval_csv)
    sizes = df.groupby("timesteps").size()
    if df.empty or sizes.nunique() != 1:
        return None
    df = df.sort_values(["timesteps", "episode"])
    shape = (len(sizes), int(sizes.iloc[0]))
    buf = io.BytesIO()
    np.savez(buf, timesteps=sizes.index.to_numpy(dtype=np.int64), results=df["return"].to_numpy().reshape(shape),
             ep_lengths=df["length"].to_numpy(dtype=np.int64).reshape(shape))
    return buf.getvalue()


def _metrics_zip(run_dir: Path, target: Path) -> None:
    names = sorted(p.name for p in run_dir.glob("*monitor.csv"))
    eval_csv = RunFolder(run_dir).eval_csv
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as z:
        if eval_csv.is_file():
            z.write(eval_csv, EVAL_CSV)
            npz = _evaluations_npz(eval_csv)
            if npz is not None:
                z.writestr("evaluations.npz", npz)
        for name in names:  # monitor.csv, env1.monitor.csv, ... -> rl-zoo3's 0.monitor.csv, 1.monitor.csv
            rank = "0" if name == "monitor.csv" else name.removeprefix("env").split(".")[0]
            z.write(run_dir / name, f"{rank}.monitor.csv")


def _clip(run_dir: Path) -> Path | None:
    """The first clip bench record wrote into ``<run>/videos/`` (hidden temporary files aside)."""
    clips = sorted(p for p in (run_dir / "videos").glob("*.mp4") if not p.name.startswith("."))
    return clips[0] if clips else None


def hub_card(manifest: dict[str, Any], results: dict[str, Any], algo: str, clip: Path | None) -> str:
    """README.md: the YAML metadata push_to_hub writes, then evaluation, usage, budget, hyperparameters."""
    env, hp = manifest["env"], manifest["hyperparams"]
    module, _, cls = str(manifest.get("algo_class") or "").partition(":")
    name, backend = hub_model_name(algo, env), str(manifest.get("backend") or "sb3")
    meta = card_metadata(cls, env, (results["mean_reward"], results["std_reward"]),
                         tags=("sbx",) if backend == "sbx" else ())
    versions = manifest.get("versions") or {}
    mean, std, n = results["mean_reward"], results["std_reward"], results["n_eval_episodes"]
    ddof1 = results["std_reward_ddof1"]
    gym_import = "import envs  # registers the suite's own env ids\n" if register_module(env) else ""
    vecnorm = (f'env = VecNormalize.load("{VECNORMALIZE}", env)\nenv.training, env.norm_reward = False, False\n'
               if hp.get("normalize") else "")
    lines = ["---", yaml.safe_dump(meta, sort_keys=False).rstrip(), "---", "",
             f"# **{cls}** Agent playing **{env}**", "",
             f"A **{cls}** agent (`{module}`) playing **{env}**, trained by the locomotion benchmark suite "
             f"(`bench train`, suite {manifest.get('suite_version')}, backend {backend}) and exported with "
             f"`bench export --format hub` in the layout of SB3's push_to_hub.", "",
             "## Evaluation", "",
             f"mean_reward {mean:.2f} +/- {std:.2f}: the mean and std (ddof=0, as SB3's evaluate_policy) of the return "
             f"over the run's {n} deterministic test episodes (test_episodes.csv)"
             + (f"; std with ddof=1: {ddof1:.2f}." if ddof1 is not None else "."),
             "results.json's eval_datetime is the time of the export; the episodes were run after training "
             f"finished ({manifest.get('finished')}).", ""]
    if clip is not None:
        lines += [f"{REPLAY}: a test episode recorded by `bench record` (`{clip.name}`).", ""]
    lines += ["## Usage (with Stable-Baselines3)", "", "```python", "import gymnasium as gym",
              f"{gym_import}from {module} import {cls}",
              "from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize", "",
              f'model = {cls}.load("{name}.zip")',
              f'env = DummyVecEnv([lambda: gym.make("{env}")])', vecnorm.rstrip("\n"),
              "obs = env.reset()", "action, _ = model.predict(obs, deterministic=True)", "```", ""]
    if backend == "sb3":
        lines += ["With rl-zoo3, after uploading this folder as `ORG/" + name + "`:", "", "```bash",
                  f"python -m rl_zoo3.load_from_hub --algo {algo} --env {env} -orga ORG -f logs/",
                  f"python -m rl_zoo3.enjoy --algo {algo} --env {env} -f logs/"
                  + (" --gym-packages envs" if gym_import else ""), "```", ""]
    else:  # rl-zoo3's ALGOS are SB3's classes: its enjoy cannot load an SBX model
        lines += [f"rl-zoo3's `load_from_hub` reads this folder, but its `enjoy` loads SB3's classes: load this "
                  f"{backend} model with `{module}.{cls}.load` as above.", ""]
    lines += ["## Training", "", "| | |", "|---|---|",
              f"| algorithm | {manifest['algo']} (`{manifest.get('algo_class')}`, backend {backend}) |",
              f"| budget | {manifest.get('timesteps'):,} steps ({manifest.get('steps_done'):,} done, "
              f"status {manifest.get('status')}) |",
              f"| wall time | {manifest.get('wall_time_s')} s ({manifest.get('steps_per_s')} steps/s) |",
              f"| seed | {manifest.get('seed')} |", f"| preset | {manifest.get('preset')} |",
              f"| hyperparameter file | {manifest.get('hyperparams_file') or '-'} |",
              f"| git commit | {manifest.get('git_commit')} |",
              "| versions | " + ", ".join(f"{k} {versions[k]}" for k in sorted(versions)) + " |", "",
              *hyperparameter_lines(manifest), ""]
    return "\n".join(line for line in lines if line is not None)


def _check_out(out: Path, run_dir: Path, force: bool) -> None:
    run, target = run_dir.resolve(), out.resolve()
    if target == run or target in run.parents:
        raise UserError(f"out '{out}' holds the run folder '{run_dir}'; export into another folder", settings=["out"])
    if out.exists() and not out.is_dir():
        raise UserError(f"out '{out}' is a file, not a folder; pass a folder for the Hub repository",
                        settings=["out"])
    if out.is_dir() and any(out.iterdir()) and not force:
        raise UserError(f"out '{out}' exists and is not empty; pass force to replace it, or another out",
                        settings=["out", "force"])


def _write(stage: Path, run_dir: Path, manifest: dict[str, Any], algo: str, results: dict[str, Any],
           clip: Path | None) -> None:
    from bench.registry import get_env

    env = manifest["env"]
    name = hub_model_name(algo, env)
    folder = RunFolder(run_dir)
    shutil.copyfile(folder.model, stage / f"{name}.zip")
    with zipfile.ZipFile(stage / f"{name}.zip") as z:
        z.extractall(stage / name)
    atomic_write_json(stage / "config.json", zip_config(stage / f"{name}.zip"))
    env_kwargs = dict(get_env(env).make_kwargs or {})
    atomic_write_text(stage / "config.yml", yaml.safe_dump(zoo_config(manifest), sort_keys=True))
    atomic_write_text(stage / "args.yml", yaml.safe_dump(zoo_args(manifest, algo, env_kwargs), sort_keys=True))
    atomic_write_text(stage / "env_kwargs.yml", yaml.safe_dump(env_kwargs))
    if manifest["hyperparams"].get("normalize"):
        shutil.copyfile(folder.vecnormalize, stage / VECNORMALIZE)
    _metrics_zip(run_dir, stage / "train_eval_metrics.zip")
    atomic_write_json(stage / "results.json", results)
    if clip is not None:
        shutil.copyfile(clip, stage / REPLAY)
    for extra in (MANIFEST, TEST_EPISODES):
        shutil.copyfile(run_dir / extra, stage / extra)
    atomic_write_text(stage / "README.md", hub_card(manifest, results, algo, clip))


def export_hub(run_dir: Path, out: Path, force: bool = False) -> Path:
    """Write ``run_dir`` as a Hub repository folder ``out`` (replacing a non-empty one only with
    ``force``); return ``out``.  Every input is checked before anything is written."""
    from bench.io import ensure_writable_dir
    from bench.lock import exclusive

    run_dir, out = Path(run_dir), Path(out)
    manifest = finished_manifest(run_dir)
    algo = zoo_algo(manifest["algo"])
    results = hub_results(run_dir, manifest)
    _check_out(out, run_dir, force)
    ensure_writable_dir(out.parent)
    with exclusive(out.parent / f".{out.name}.lock", str(out)):  # beside it: upload_folder must not see it
        _check_out(out, run_dir, force)
        stage, old = (out.parent / f".{out.name}.{kind}-{os.getpid()}" for kind in ("new", "old"))
        for folder in (stage, old):
            shutil.rmtree(folder, ignore_errors=True)
        try:
            stage.mkdir()
            _write(stage, run_dir, manifest, algo, results, _clip(run_dir))
            moved = out.exists()
            if moved:
                os.replace(out, old)  # an empty folder or, with --force, the export it replaces
            try:
                os.replace(stage, out)
            except BaseException:
                if moved:
                    os.replace(old, out)
                raise
        finally:
            shutil.rmtree(stage, ignore_errors=True)
            shutil.rmtree(old, ignore_errors=True)
    return out
