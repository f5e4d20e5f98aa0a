"""``bench export RUN --format zoo``: a run folder in rl-zoo3's log layout, with a model card.

rl-zoo3's ``enjoy`` (``python -m rl_zoo3.enjoy --algo ppo --env Pendulum-v1 -f DIR --exp-id 1``)
and its ``push_to_hub`` read::

    <out>/<zoo algo>/<env>_<exp id>/
      <env>.zip                  the run's final model.zip
      <env>/config.yml           the hyperparameters as a zoo entry (normalize, policy_kwargs strings,
                                 lin_ schedules, n_timesteps: what bench.zoo reads back)
      <env>/args.yml             the zoo's command-line arguments it reads (env_kwargs, seed, ...)
      <env>/vecnormalize.pkl     the run's VecNormalize statistics (runs that normalise)
      README.md                  model card: env, algo, budget, evaluation with its interval,
                                 hyperparameters with their sources, commit, versions
      manifest, eval.csv         the run's own records (bench.runfolder's MANIFEST, EVAL_CSV), unchanged

The folder is written beside its final place and renamed into it, so an interrupted export
leaves no half folder that ``enjoy`` would pick as the latest experiment.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import yaml

from bench.errors import UserError
from bench.io import atomic_write_text, ensure_writable_dir
from bench.runfolder import EVAL_CSV, MANIFEST, MODEL, VECNORMALIZE, RunFolder

__all__ = ["ZOO_ALGOS", "zoo_config", "model_card", "export_zoo", "finished_manifest", "card_metadata",
           "hyperparameter_lines"]

#: rl-zoo3's ALGOS names (rl_zoo3/utils.py)
ZOO_ALGOS = ("a2c", "ars", "crossq", "ddpg", "dqn", "ppo", "ppo_lstm", "qrdqn", "sac", "td3", "tqc", "trpo")


def zoo_algo(algo: str) -> str:
    """The rl-zoo3 name of a suite algorithm, or UserError for one the zoo has no class for."""
    from bench.registry import get_algo

    name = algo.replace("-", "_")
    if name not in ZOO_ALGOS or get_algo(algo).env_wrapper:
        raise UserError(f"{algo} runs cannot be exported for rl-zoo3: its enjoy knows {', '.join(ZOO_ALGOS)} "
                        f"with their plain classes and no suite wrapper; export a run of one of those")
    return name


def finished_manifest(run_dir: Path) -> dict[str, Any]:
    """The manifest of a finished run folder with what an export copies (model.zip, and
    vecnormalize.pkl when it normalised); :class:`UserError` naming what is missing otherwise."""
    from bench.evaluate import COUNTED_STATUSES
    from bench.runfolder import ManifestError

    folder = RunFolder(run_dir)
    if not folder.has_manifest():
        raise UserError(f"'{run_dir}' is not a run folder (no {MANIFEST}); pass a folder written by bench train")
    try:
        manifest = folder.read_manifest()
    except ManifestError as exc:
        raise UserError(f"run '{run_dir}': {exc}; pass a folder written by bench train") from None
    if manifest.get("status") not in COUNTED_STATUSES or not folder.model.is_file():
        raise UserError(f"run '{run_dir}' is not finished (status {manifest.get('status')}, "
                        f"{MODEL} {'present' if folder.model.is_file() else 'missing'}); "
                        f"finish it with `bench train --resume` first")
    manifest["hyperparams"] = dict(manifest.get("hyperparams") or {})
    if manifest["hyperparams"].get("normalize") and not folder.vecnormalize.is_file():
        raise UserError(f"run '{run_dir}' normalised observations but has no {VECNORMALIZE}; it cannot be played")
    return manifest


def card_metadata(model_name: str, env: str, mean_std: tuple[float, float] | None,
                  tags: tuple[str, ...] = ()) -> dict[str, Any]:
    """A Hugging Face model card's YAML metadata as huggingface_sb3 writes it for an SB3 model: the
    library, the tags, and a ``model-index`` whose metric ``mean_reward`` is "mean +/- std"."""
    meta: dict[str, Any] = {"library_name": "stable-baselines3",
                            "tags": [env, "deep-reinforcement-learning", "reinforcement-learning", "stable-baselines3",
                                     *tags]}
    if mean_std is not None:
        meta["model-index"] = [{"name": model_name, "results": [{
            "task": {"type": "reinforcement-learning", "name": "reinforcement-learning"},
            "dataset": {"name": env, "type": env},
            "metrics": [{"type": "mean_reward", "name": "mean_reward",
                         "value": f"{mean_std[0]:.2f} +/- {mean_std[1]:.2f}"}]}]}]
    return meta


def hyperparameter_lines(manifest: dict[str, Any]) -> list[str]:
    """The model card's hyperparameter table: every resolved value with where it came from."""
    hp, sources = manifest["hyperparams"], manifest.get("hyperparams_sources") or {}
    return ["## Hyperparameters", "", "| key | value | source |", "|---|---|---|",
            *(f"| {k} | `{hp[k]!r}` | {sources.get(k, '-')} |" for k in sorted(hp))]


def zoo_config(manifest: dict[str, Any]) -> dict[str, Any]:
    """The run's resolved hyperparameters as an rl-zoo3 entry: constructor arguments that differ
    from the class defaults, plus the zoo keys (``n_timesteps``, ``n_envs``, ``normalize``,
    ``policy_kwargs``, ``lin_`` schedules, action noise) in the zoo's own spellings."""
    from bench.config import ACTIVATIONS, SUITE_KEYS, algo_schema
    from bench.registry import get_algo

    algo, hp = manifest["algo"], dict(manifest["hyperparams"])
    schema, wrapper_keys = algo_schema(algo), get_algo(algo).extra_schema()
    cfg: dict[str, Any] = {k: v for k, v in hp.items()
                           if k not in SUITE_KEYS and k not in wrapper_keys and k in schema and v != schema[k][1]}
    cfg.update(n_timesteps=int(manifest["timesteps"]), policy=hp["policy"], n_envs=int(hp["n_envs"]))
    if hp.get("normalize"):
        cfg["normalize"] = f"dict(norm_obs=True, norm_reward={bool(hp.get('norm_reward', True))})"
    for key, switch in (("learning_rate", "learning_rate_schedule"), ("clip_range", "clip_range_schedule")):
        if hp.get(switch) == "linear":
            cfg[key] = f"lin_{hp[key]}"
    if hp.get("noise_type") not in (None, "none"):
        cfg.update(noise_type=hp["noise_type"], noise_std=hp["noise_std"])
    policy = {k: hp[k] for k in ("net_arch", "log_std_init", "ortho_init") if hp.get(k) is not None}
    policy.update(hp.get("policy_kwargs_extra") or {})
    parts = [f"{k}={v!r}" for k, v in policy.items()]
    if hp.get("activation_fn"):
        parts.append(f"activation_fn=nn.{ACTIVATIONS[hp['activation_fn']]}")
    if parts:
        cfg["policy_kwargs"] = f"dict({', '.join(parts)})"
    return dict(sorted(cfg.items()))


def zoo_args(manifest: dict[str, Any], algo: str, env_kwargs: dict | None) -> dict[str, Any]:
    """args.yml: the zoo arguments ``enjoy`` reads (``env_kwargs``) and the ones it records."""
    return {"algo": algo, "env": manifest["env"], "env_kwargs": env_kwargs or None, "seed": manifest["seed"],
            "n_timesteps": int(manifest["timesteps"]), "eval_freq": manifest.get("eval_freq"),
            "eval_episodes": manifest.get("eval_episodes"), "hyperparams": None, "trained_agent": "",
            "exported_from": "bench train (locomotion-bench)"}


def _final_eval(run_dir: Path) -> tuple[int, int, float, float, int] | None:
    """(step, episodes, mean, std ddof=1, number of evaluations) of eval.csv's last evaluation."""
    import pandas as pd

    path = RunFolder(run_dir).eval_csv
    if not path.is_file():
        return None
    df = pd.read_csv(path)
    if df.empty:
        return None
    last = df[df["timesteps"] == df["timesteps"].max()]["return"]
    std = float(last.std(ddof=1)) if len(last) > 1 else float("nan")
    return int(df["timesteps"].max()), len(last), float(last.mean()), std, int(df["timesteps"].nunique())


def model_card(manifest: dict[str, Any], run_dir: Path, algo: str, out: Path, exp_id: int) -> str:
    """README.md of the export: a Hugging Face model card (YAML metadata, then Markdown)."""
    env = manifest["env"]
    final = _final_eval(run_dir)
    versions = manifest.get("versions") or {}
    meta = card_metadata(algo.upper(), env, final[2:4] if final else None)
    lines = ["---", yaml.safe_dump(meta, sort_keys=False).rstrip(), "---", "",
             f"# {algo.upper()} on {env}", "",
             f"A {manifest.get('algo_class', algo)} policy for `{env}`, trained by the locomotion benchmark suite "
             f"(`bench train`, suite {manifest.get('suite_version')}) and exported in rl-zoo3's layout.", "",
             "## Evaluation", ""]
    if final:
        lines.append(f"Final evaluation at {final[0]:,} steps: mean return {final[2]:.2f} +- {final[3]:.2f} "
                     f"(std ddof=1) over {final[1]} episodes, deterministic policy, evaluation env seeded "
                     f"{manifest.get('eval_seed')}.")
    else:
        lines.append("The run has no evaluation (eval.csv is empty or missing).")
    interval = (f"Evaluated every {manifest['eval_freq']:,} steps with {manifest.get('eval_episodes')} episodes each "
                f"({final[4] if final else 0} evaluations in eval.csv, one row per episode)."
                if manifest.get("eval_freq") else "No periodic evaluation (eval_freq 0).")
    lines += ["", interval, "",
              "## Training", "",
              "| | |", "|---|---|",
              f"| algorithm | {manifest['algo']} (`{manifest.get('algo_class')}`) |",
              f"| budget | {manifest.get('timesteps'):,} steps ({manifest.get('steps_done'):,} done, "
              f"status {manifest.get('status')}) |",
              f"| seed | {manifest.get('seed')} |",
              f"| preset | {manifest.get('preset')} |",
              f"| hyperparameter file | {manifest.get('hyperparams_file') or '-'} |",
              f"| wall time | {manifest.get('wall_time_s')} s ({manifest.get('steps_per_s')} steps/s) |",
              f"| git commit | {manifest.get('git_commit')} |",
              "| versions | " + ", ".join(f"{k} {versions[k]}" for k in sorted(versions)) + " |", "",
              *hyperparameter_lines(manifest)]
    lines += ["", "## Usage", "", "```bash",
              f"python -m rl_zoo3.enjoy --algo {algo} --env {env} -f {out} --exp-id {exp_id} --no-render"
              + (" --gym-packages envs" if register_module(env) else ""),
              "```", "", "or, with the suite installed, on the run folder itself:", "", "```python",
              "import bench", "model, env = bench.load_run(RUN_DIR)", "```", ""]
    return "\n".join(lines)


def register_module(env: str) -> str | None:
    from bench.registry import get_env

    return get_env(env).register_module


def export_zoo(run_dir: Path, out: Path, exp_id: int = 1) -> Path:
    """Write ``run_dir`` in rl-zoo3's layout under ``out``; return ``<out>/<algo>/<env>_<exp_id>``."""
    from bench.lock import exclusive
    from bench.registry import get_env

    run_dir, out = Path(run_dir), Path(out)
    manifest, folder = finished_manifest(run_dir), RunFolder(run_dir)
    hp = manifest["hyperparams"]
    if exp_id < 1:
        raise UserError(f"exp_id must be >= 1 (rl-zoo3's <env>_<id> folders), got {exp_id}", settings=["exp_id"])
    algo, env = zoo_algo(manifest["algo"]), manifest["env"]
    config = zoo_config(manifest)
    args = zoo_args(manifest, algo, dict(get_env(env).make_kwargs or {}))
    card = model_card(manifest, run_dir, algo, out, exp_id)
    parent = out / algo
    target = parent / f"{env}_{exp_id}"
    if target.exists():
        raise UserError(f"'{target}' already exists; pass another exp_id or out, or remove it",
                        settings=["exp_id", "out"])
    ensure_writable_dir(parent)
    with exclusive(parent / ".bench.lock", str(parent)):
        stage = parent / f".{target.name}.new-{os.getpid()}"
        shutil.rmtree(stage, ignore_errors=True)
        try:
            (stage / env).mkdir(parents=True)
            shutil.copyfile(folder.model, stage / f"{env}.zip")
            if hp.get("normalize"):
                shutil.copyfile(folder.vecnormalize, stage / env / VECNORMALIZE)
            atomic_write_text(stage / env / "config.yml", yaml.safe_dump(config, sort_keys=True))
            atomic_write_text(stage / env / "args.yml", yaml.safe_dump(args, sort_keys=True))
            atomic_write_text(stage / "README.md", card)
            for name in (MANIFEST, EVAL_CSV):
                if (run_dir / name).is_file():
                    shutil.copyfile(run_dir / name, stage / name)
            if target.exists():
                raise UserError(f"'{target}' appeared while exporting; pass another exp_id or out",
                                settings=["exp_id", "out"])
            os.replace(stage, target)
        finally:
            shutil.rmtree(stage, ignore_errors=True)
    return target
