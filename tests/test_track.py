"""--track mlflow (bench.track): a real local MLflow store written by training and read back with
MLflow's own client."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from bench.config import RunSpec
from bench.errors import UserError
from bench.track import check_tracking, resolve_uri

mlflow = pytest.importorskip("mlflow")
pytestmark = pytest.mark.slow  # MLflow creates its SQLite schema (several seconds) per store


def _client(uri: str):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=uri)


def test_train_with_track_logs_params_tags_evaluations_and_the_manifest(tmp_path):
    env = {**os.environ, "BENCH_HOME": str(tmp_path / "home")}
    proc = subprocess.run([sys.executable, "-m", "bench", "train", "--algo", "ppo", "--env", "Pendulum-v1",
                           "--preset", "sb3", "--set", "n_steps=128", "--set", "n_epochs=1", "--timesteps", "512",
                           "--eval-freq", "256", "--eval-episodes", "2", "--track", "mlflow", "--quiet"],
                          capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    run_dir = tmp_path / "home" / "results" / "Pendulum-v1" / "ppo" / "seed0"
    manifest = json.loads((run_dir / "manifest.json").read_text())
    store = tmp_path / "home" / "mlruns"
    uri = f"sqlite:///{store.resolve() / 'mlflow.db'}"
    assert manifest["tracking"]["tracking_uri"] == uri and (store / "mlflow.db").is_file()

    mlflow.set_tracking_uri(uri)
    runs = mlflow.search_runs(experiment_names=["bench"])
    assert len(runs) == 1
    row = runs.iloc[0]
    assert row["run_id"] == manifest["tracking"]["run_id"] and row["status"] == "FINISHED"
    assert (row["tags.env"], row["tags.algo"], row["tags.seed"], row["tags.preset"]) == ("Pendulum-v1", "ppo", "0", "sb3")
    assert row["tags.git_commit"] == str(manifest["git_commit"]) and row["tags.host"] == manifest["host"]["hostname"]
    assert (row["params.n_steps"], row["params.n_epochs"], row["params.gamma"], row["params.timesteps"]) == (
        "128", "1", "0.99", "512")
    assert row["params.net_arch"] == "null" and row["params.policy"] == "MlpPolicy"

    client = _client(uri)
    evals = pd.read_csv(run_dir / "eval.csv")
    want = evals.groupby("timesteps")["return"].mean()
    history = client.get_metric_history(row["run_id"], "eval/mean_return")
    assert [m.step for m in history] == [0, 256, 512] == list(want.index)
    assert [m.value for m in history] == pytest.approx(list(want.values))
    lengths = client.get_metric_history(row["run_id"], "eval/mean_length")
    assert [m.value for m in lengths] == [200.0, 200.0, 200.0]
    assert client.get_metric_history(row["run_id"], "eval/success_rate") == []  # Pendulum reports no success

    local = client.download_artifacts(row["run_id"], "manifest.json", str(tmp_path))
    assert json.loads(Path(local).read_text()) == manifest and manifest["status"] == "complete"


def test_tracking_keeps_the_runs_own_on_eval_and_ends_with_its_status(tmp_path):
    from bench.train import train

    seen = []

    def on_eval(steps, returns):  # e.g. tuning's pruning: stop after the evaluation at 256
        seen.append((steps, len(returns)))
        return steps < 256

    store = tmp_path / "store"
    spec = RunSpec(env="Pendulum-v1", algo="ppo", timesteps=1024, preset="sb3", out=tmp_path / "runs",
                   overrides={"n_steps": 128, "n_epochs": 1}, eval_freq=256, eval_episodes=1, progress=False,
                   track="mlflow", tracking_uri=str(store))
    result = train(spec, on_eval=on_eval)
    assert result.manifest["status"] == "stopped" and seen == [(0, 1), (256, 1)]
    client = _client(f"sqlite:///{store.resolve() / 'mlflow.db'}")
    run = client.get_run(result.manifest["tracking"]["run_id"])
    assert run.info.status == "FINISHED" and run.data.tags["bench.run_dir"] == str(result.run_dir)
    assert [m.step for m in client.get_metric_history(run.info.run_id, "eval/mean_return")] == [0, 256]
    assert (store / "artifacts").is_dir()


def test_tracking_arguments_are_checked_before_anything_is_written(tmp_path, monkeypatch):
    spec = RunSpec(env="Pendulum-v1", algo="ppo", out=tmp_path, tracking_uri="x")
    with pytest.raises(UserError, match="tracking_uri needs track mlflow"):
        check_tracking(spec)
    (tmp_path / "afile").write_text("")
    with pytest.raises(UserError, match="is a file, not a folder"):
        resolve_uri(str(tmp_path / "afile"))
    assert resolve_uri("http://host:5000") == ("http://host:5000", None)
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mlflow" else real(name, *a))
    proc_spec = RunSpec(env="Pendulum-v1", algo="ppo", out=tmp_path / "out", track="mlflow")
    with pytest.raises(UserError, match=r"track mlflow needs MLflow; install it with `pip install mlflow-skinny`"):
        from bench.train import train

        train(proc_spec)
    assert not (tmp_path / "out").exists()


def test_grid_with_track_logs_every_cell_to_one_store(tmp_path):
    store = tmp_path / "store"
    proc = subprocess.run([sys.executable, "-m", "bench", "grid", "--envs", "Pendulum-v1", "--algos", "ppo",
                           "--seeds", "0-1", "--timesteps", "256", "--eval-freq", "128", "--episodes", "1",
                           "--set", "n_steps=128", "--set", "n_epochs=1", "--workers", "2", "--allow-dirty", "--quiet",
                           "--out", str(tmp_path / "grid"), "--track", "mlflow", "--tracking-uri", str(store)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    client = _client(f"sqlite:///{store.resolve() / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("bench").experiment_id])
    assert sorted(r.data.tags["seed"] for r in runs) == ["0", "1"] and {r.info.status for r in runs} == {"FINISHED"}
    for r in runs:
        m = json.loads((tmp_path / "grid" / "Pendulum-v1" / "ppo" / f"seed{r.data.tags['seed']}" / "manifest.json")
                       .read_text())
        assert m["tracking"]["run_id"] == r.info.run_id
        assert [x.step for x in client.get_metric_history(r.info.run_id, "eval/mean_return")] == [0, 128, 256]


def test_tune_with_track_logs_every_trial_with_its_study_and_number(tmp_path):
    from bench.cli import main
    from tests.tune.tune_helpers import tune_args

    store = tmp_path / "store"
    assert main(tune_args(tmp_path, "a2c", 2, 200, "--track", "mlflow", "--tracking-uri", str(store),
                          eval_freq=100)) == 0
    client = _client(f"sqlite:///{store.resolve() / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("bench").experiment_id])
    assert sorted((r.data.tags["tune.study"], r.data.tags["tune.trial"]) for r in runs) == [
        ("a2c-Pendulum-v1", "0"), ("a2c-Pendulum-v1", "1")]
    for r in runs:
        assert r.info.status == "FINISHED" and r.data.tags["algo"] == "a2c"
        assert [m.step for m in client.get_metric_history(r.info.run_id, "eval/mean_return")] == [0, 100, 200]


def test_a_store_failing_during_training_warns_and_training_completes(tmp_path, monkeypatch):
    from bench.errors import BenchWarning
    from bench.track import MlflowTracker
    from bench.train import train

    calls = []

    def broken_flush(self):
        calls.append(1)
        raise OSError("database is locked")

    monkeypatch.setattr(MlflowTracker, "flush", broken_flush)
    spec = RunSpec(env="Pendulum-v1", algo="ppo", timesteps=256, preset="sb3", out=tmp_path / "runs",
                   overrides={"n_steps": 128, "n_epochs": 1}, eval_freq=128, eval_episodes=1, progress=False,
                   track="mlflow", tracking_uri=str(tmp_path / "store"))
    with pytest.warns(BenchWarning, match=r"--track mlflow: logging stopped at step 0 \(OSError: database is locked\)"):
        result = train(spec)
    assert result.manifest["status"] == "complete" and len(calls) == 1  # not retried after the failure
    assert len(pd.read_csv(result.run_dir / "eval.csv")) == 3
