"""bench export --format hub (bench.hub): the folder SB3's push_to_hub uploads, its model card's
metadata, its metric from the run's test episodes, the model loading with plain SB3 and rl-zoo3's
load_from_hub reading it back; bad input is one error line and nothing written."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from bench.config import RunSpec
from bench.errors import UserError
from bench.export import zoo_config
from bench.hub import export_hub

pytestmark = pytest.mark.slow  # trains a run, tests it, exports it; a subprocess per CLI check

ENV = "Pendulum-v1"
FILES = ["README.md", "args.yml", "config.json", "config.yml", "env_kwargs.yml", "manifest.json", "ppo-Pendulum-v1",
         "ppo-Pendulum-v1.zip", "replay.mp4", "results.json", "test_episodes.csv", "train_eval_metrics.zip",
         "vec_normalize.pkl"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    from bench.grid.cell import evaluate_cell
    from bench.train import train

    out = tmp_path_factory.mktemp("runs")
    spec = RunSpec(env=ENV, algo="ppo", timesteps=512, preset="sb3", out=out, eval_freq=256, eval_episodes=2,
                   progress=False, overrides={"normalize": True, "n_steps": 256, "n_epochs": 2, "net_arch": [16]})
    run = train(spec).run_dir
    evaluate_cell(run, 3, out)  # the run's test episodes, as bench grid writes them
    (run / "videos").mkdir()
    (run / "videos" / "episode-seed1000.mp4").write_bytes(b"a clip bench record wrote")
    return run


def _bench(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bench", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def _front_matter(card: str) -> dict:
    assert card.startswith("---\n")
    return yaml.safe_load(card.split("---\n")[1])


def test_hub_export_writes_push_to_hubs_files_with_the_test_episodes_metric(run_dir, tmp_path):
    import datetime

    started = datetime.datetime.now()
    proc = _bench("export", "--run", str(run_dir), "--format", "hub", "--out", str(tmp_path / "hub"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    hub = tmp_path / "hub"
    assert sorted(p.name for p in hub.iterdir()) == FILES
    assert (hub / "ppo-Pendulum-v1.zip").read_bytes() == (run_dir / "model.zip").read_bytes()
    assert (hub / "vec_normalize.pkl").read_bytes() == (run_dir / "vecnormalize.pkl").read_bytes()
    assert (hub / "replay.mp4").read_bytes() == b"a clip bench record wrote"
    assert sorted(p.name for p in (hub / "ppo-Pendulum-v1").iterdir()) == sorted(
        zipfile.ZipFile(run_dir / "model.zip").namelist())

    returns = pd.read_csv(run_dir / "test_episodes.csv")["return"].to_numpy()
    results = json.loads((hub / "results.json").read_text())
    assert results["mean_reward"] == pytest.approx(np.mean(returns), abs=1e-9)
    assert results["std_reward"] == pytest.approx(np.std(returns), abs=1e-9)  # ddof=0, as evaluate_policy
    assert (results["n_eval_episodes"], results["is_deterministic"]) == (3, True)
    assert started <= datetime.datetime.fromisoformat(results["eval_datetime"]) <= datetime.datetime.now()

    card = (hub / "README.md").read_text()
    meta = _front_matter(card)
    assert meta["library_name"] == "stable-baselines3"
    assert {"reinforcement-learning", "stable-baselines3", ENV} <= set(meta["tags"])
    (result,) = meta["model-index"][0]["results"]
    assert meta["model-index"][0]["name"] == "PPO" and result["dataset"] == {"name": ENV, "type": ENV}
    assert result["metrics"] == [{"type": "mean_reward", "name": "mean_reward",
                                  "value": f"{np.mean(returns):.2f} +/- {np.std(returns):.2f}"}]
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert f"| git commit | {manifest['git_commit']} |" in card
    assert f"| budget | 512 steps (512 done, status complete) |" in card
    assert f"| wall time | {manifest['wall_time_s']} s" in card
    assert "| n_steps | `256` | --set |" in card and "| gamma | `0.99` | class default |" in card
    assert "replay.mp4: a test episode recorded by `bench record` (`episode-seed1000.mp4`)" in card
    assert f"std with ddof=1: {np.std(returns, ddof=1):.2f}" in card

    assert yaml.safe_load((hub / "config.yml").read_text()) == zoo_config(manifest)
    config = json.loads((hub / "config.json").read_text())
    assert config["n_steps"] == 256 and config["system_info"]["Stable-Baselines3"] == manifest["versions"][
        "stable-baselines3"]
    metrics = zipfile.ZipFile(hub / "train_eval_metrics.zip")
    assert sorted(metrics.namelist()) == ["0.monitor.csv", "eval.csv", "evaluations.npz"]
    with metrics.open("evaluations.npz") as f:
        npz = np.load(f)
        evals = pd.read_csv(run_dir / "eval.csv")
        assert npz["timesteps"].tolist() == [0, 256, 512]
        np.testing.assert_allclose(npz["results"].ravel(), evals["return"])


def test_the_model_card_parses_with_huggingface_hub(run_dir, tmp_path):
    hf = pytest.importorskip("huggingface_hub")
    hub = export_hub(run_dir, tmp_path / "hub")
    card = hf.ModelCard.load(hub / "README.md")
    (ev,) = card.data.eval_results
    returns = pd.read_csv(run_dir / "test_episodes.csv")["return"]
    assert (ev.task_type, ev.dataset_type, ev.metric_type) == ("reinforcement-learning", ENV, "mean_reward")
    assert ev.metric_value == f"{returns.mean():.2f} +/- {np.std(returns):.2f}"
    assert card.data.library_name == "stable-baselines3"


def test_the_exported_files_alone_replay_the_first_test_episode_with_plain_sb3(run_dir, tmp_path):
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from bench.evaluate import TEST_SEED_BASE

    hub = export_hub(run_dir, tmp_path / "hub")
    model = PPO.load(hub / "ppo-Pendulum-v1.zip", device="cpu")
    env = VecNormalize.load(str(hub / "vec_normalize.pkl"), DummyVecEnv([lambda: Monitor(gym.make(ENV))]))
    env.training, env.norm_reward = False, False
    env.seed(TEST_SEED_BASE)  # bench's first test episode
    returns, _ = evaluate_policy(model, env, n_eval_episodes=1, deterministic=True, return_episode_rewards=True)
    assert returns[0] == pytest.approx(pd.read_csv(hub / "test_episodes.csv")["return"].iloc[0], rel=1e-5)


def test_rl_zoo3_load_from_hub_reads_the_folder_into_its_log_layout(run_dir, tmp_path, monkeypatch):
    pytest.importorskip("rl_zoo3")
    import rl_zoo3.load_from_hub as zoo_hub

    hub = export_hub(run_dir, tmp_path / "hub")
    # the download, offline: the Hub's file of that name is the exported folder's
    monkeypatch.setattr(zoo_hub, "load_from_hub", lambda repo_id, filename: str(hub / filename))
    zoo_hub.download_from_hub("ppo", ENV, exp_id=1, folder=str(tmp_path / "logs"), organization="org")
    log = tmp_path / "logs" / "ppo" / f"{ENV}_1"
    assert (log / f"{ENV}.zip").read_bytes() == (run_dir / "model.zip").read_bytes()
    assert (log / ENV / "vecnormalize.pkl").read_bytes() == (run_dir / "vecnormalize.pkl").read_bytes()
    from rl_zoo3.utils import get_saved_hyperparams

    hyperparams, stats = get_saved_hyperparams(str(log / ENV), test_mode=True)
    assert hyperparams["normalize"] == "dict(norm_obs=True, norm_reward=True)" and stats == str(log / ENV)
    assert sorted(p.name for p in log.glob("*.csv")) == ["0.monitor.csv", "eval.csv"]


def test_bad_input_is_one_error_line_and_writes_nothing(run_dir, tmp_path):
    out = tmp_path / "hub"
    proc = _bench("export", "--run", str(tmp_path / "nope"), "--format", "hub", "--out", str(out), cwd=tmp_path)
    assert (proc.returncode, proc.stderr.strip()) == (2, f"error: '{tmp_path / 'nope'}' is not a run folder (no "
                                                         f"manifest.json); pass a folder written by bench train")
    unfinished = tmp_path / "unfinished"
    shutil.copytree(run_dir, unfinished)
    m = json.loads((unfinished / "manifest.json").read_text())
    (unfinished / "manifest.json").write_text(json.dumps({**m, "status": "running"}))
    with pytest.raises(UserError, match=r"is not finished \(status running, model.zip present\)"):
        export_hub(unfinished, out)
    untested = tmp_path / "untested"
    shutil.copytree(run_dir, untested)
    (untested / "test_episodes.csv").unlink()
    with pytest.raises(UserError, match=r"has no test episodes \(test_episodes.csv\), whose mean and std"):
        export_hub(untested, out)
    with pytest.raises(UserError, match=r"holds the run folder"):
        export_hub(run_dir, run_dir.parent, force=True)
    assert not out.exists()

    out.mkdir()  # an empty folder is taken
    assert export_hub(run_dir, out) == out and (out / "results.json").is_file()
    (out / "mine.txt").write_text("not an export")
    proc = _bench("export", "--run", str(run_dir), "--format", "hub", "--out", str(out), cwd=tmp_path)
    assert (proc.returncode, proc.stderr.strip()) == (
        2, f"error: --out '{out}' exists and is not empty; pass --force to replace it, or another --out")
    assert (out / "mine.txt").read_text() == "not an export"
    proc = _bench("export", "--run", str(run_dir), "--format", "hub", "--out", str(out), "--exp-id", "2", cwd=tmp_path)
    assert proc.stderr.strip().startswith("error: --exp-id is rl-zoo3's experiment id, for --format zoo")
    assert export_hub(run_dir, out, force=True) == out
    assert sorted(p.name for p in out.iterdir()) == FILES  # replaced, not merged
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".hub.")) == [".hub.lock"]


def test_an_export_that_fails_midway_leaves_the_old_folder_and_no_half_one(run_dir, tmp_path, monkeypatch):
    import bench.hub

    out = export_hub(run_dir, tmp_path / "hub")
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}

    def broken(*_a, **_k):
        raise OSError("disk gone")

    monkeypatch.setattr(bench.hub, "hub_card", broken)  # the last file written
    with pytest.raises(OSError, match="disk gone"):
        export_hub(run_dir, out, force=True)
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hub.lock", "hub"]


def test_an_sbx_runs_card_tags_it_and_loads_it_with_sbx(run_dir):
    from bench.export import finished_manifest
    from bench.hub import hub_card, hub_results

    manifest = {**finished_manifest(run_dir), "backend": "sbx", "algo_class": "sbx:PPO"}
    card = hub_card(manifest, hub_results(run_dir, manifest), "ppo", None)
    assert _front_matter(card)["tags"][-1] == "sbx"
    assert "from sbx import PPO\n" in card and 'model = PPO.load("ppo-Pendulum-v1.zip")' in card
    assert "load this sbx model with `sbx.PPO.load` as above" in card and "rl_zoo3.enjoy" not in card
