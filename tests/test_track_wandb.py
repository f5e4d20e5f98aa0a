"""--track wandb (bench.track.wandb_tracker): a real offline wandb run written by training and read
back with wandb's own reader: ``wandb leet inspect`` prints the records of the run's ``.wandb`` log
as protobuf text, parsed here into wandb's own ``Record`` messages."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from bench.config import RunSpec
from bench.errors import UserError

TRAIN = ["--algo", "ppo", "--env", "Pendulum-v1", "--preset", "sb3", "--set", "n_steps=128", "--set", "n_epochs=1"]


def _wandb_env(tmp_path: Path) -> dict[str, str]:
    """wandb's own folders (cache, config, data, artifacts, temporary files) under tmp_path; the
    user's wandb settings of this shell left out, so the suite's defaults (offline, silent) apply."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("WANDB_")}
    for name in ("CACHE", "CONFIG", "DATA", "ARTIFACT"):
        env[f"WANDB_{name}_DIR"] = str(tmp_path / "wandb-home" / name.lower())
    return {**env, "TMPDIR": str(tmp_path), "WANDB_SILENT": "true"}


def _records(run_folder: Path) -> list:
    from google.protobuf import text_format
    from wandb.proto.wandb_internal_pb2 import Record

    text = subprocess.run([sys.executable, "-m", "wandb", "leet", "inspect", str(run_folder)], capture_output=True,
                          text=True, check=True, timeout=120).stdout
    chunks = [c for c in re.split(r"^# record \d+: \S+\n", text, flags=re.M) if c.strip()]
    return [text_format.Parse(c, Record()) for c in chunks]


def _one(records, kind: str):
    found = [getattr(r, kind) for r in records if r.WhichOneof("record_type") == kind]
    assert len(found) == 1, (kind, len(found))
    return found[0]


def _history(records) -> list[dict]:
    """One dict per logged row, without wandb's own keys (_step, _runtime, _timestamp)."""
    rows = [{"/".join(i.nested_key) or i.key: json.loads(i.value_json) for i in r.history.item}
            for r in records if r.WhichOneof("record_type") == "history"]
    return [{k: v for k, v in row.items() if not k.startswith("_") or k == "_step"} for row in rows]


def _services(pid: int) -> list[str]:
    """Command lines of wandb service processes started by ``pid`` that are still alive."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            cmd = (proc / "cmdline").read_bytes().split(b"\0") if proc.name.isdigit() else []
        except OSError:
            continue
        if cmd and cmd[0].endswith(b"wandb-core") and b"--pid" in cmd and cmd[cmd.index(b"--pid") + 1] == str(pid).encode():
            found.append(b" ".join(cmd).decode())
    return found


def _gone(pid: int, seconds: float = 10.0) -> list[str]:
    deadline = time.monotonic() + seconds
    while _services(pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    return _services(pid)


@pytest.mark.slow
def test_train_with_track_wandb_logs_config_evaluations_and_the_manifest_offline(tmp_path):
    pytest.importorskip("wandb")
    env = {**_wandb_env(tmp_path), "BENCH_HOME": str(tmp_path / "home")}
    proc = subprocess.Popen([sys.executable, "-m", "bench", "train", *TRAIN, "--timesteps", "512", "--eval-freq", "256",
                             "--eval-episodes", "2", "--track", "wandb", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-3000:]
    assert "wandb:" not in out + err  # silent: bench's own line only
    assert _gone(proc.pid) == []  # the service process ended with the command

    run_dir = tmp_path / "home" / "results" / "Pendulum-v1" / "ppo" / "seed0"
    manifest = json.loads((run_dir / "manifest.json").read_text())
    tracking = manifest["tracking"]
    run_id = tracking["run_id"]
    assert {k: v for k, v in tracking.items() if k != "dir"} == {
        "backend": "wandb", "mode": "offline", "project": "bench", "run_id": run_id}
    # the default rule: wandb's dir is the runs root ($BENCH_HOME), the path recorded relative to the cwd
    assert re.fullmatch(rf"home/wandb/offline-run-\d{{8}}_\d{{6}}-{run_id}", tracking["dir"])
    wandb_run = tmp_path / tracking["dir"]
    assert (wandb_run / f"run-{run_id}.wandb").is_file()

    records = _records(wandb_run)
    run = _one(records, "run")
    config = {u.key: json.loads(u.value_json) for u in run.config.update if u.key != "_wandb"}
    bench = config.pop("bench")
    assert config == manifest["hyperparams"] and (config["n_steps"], config["net_arch"]) == (128, None)
    assert bench == {"env": "Pendulum-v1", "algo": "ppo", "seed": 0, "preset": "sb3",
                     "git_commit": manifest["git_commit"], "host": manifest["host"]["hostname"],
                     "hyperparams_file": "", "run_dir": str(run_dir.resolve()), "timesteps": 512,
                     "eval_freq": 256, "eval_episodes": 2, "hyperparams_sources": manifest["hyperparams_sources"]}
    assert (run.run_id, run.project, run.display_name, run.run_group, list(run.tags)) == (
        run_id, "bench", "Pendulum-v1/ppo/seed0", "Pendulum-v1/ppo", ["Pendulum-v1", "ppo", "sb3"])

    evals = pd.read_csv(run_dir / "eval.csv").groupby("timesteps")
    want = [{"_step": int(step), "eval/mean_return": float(rows["return"].mean()),
             "eval/mean_length": float(rows["length"].mean())} for step, rows in evals]
    history = _history(records)
    assert [h["_step"] for h in history] == [0, 256, 512]
    assert history == want  # the values eval.csv has, at its steps; Pendulum reports no success
    assert {h["eval/mean_length"] for h in history} == {200.0}

    assert json.loads((wandb_run / "files" / "manifest.json").read_text()) == manifest
    assert manifest["status"] == "complete" and _one(records, "exit").exit_code == 0
    assert "manifest.json" in [f.path for r in records if r.WhichOneof("record_type") == "files" for f in r.files.files]


@pytest.mark.slow
def test_tracking_uri_is_wandbs_dir_and_a_stopped_run_exits_zero(tmp_path, monkeypatch):
    wandb = pytest.importorskip("wandb")
    from bench.train import train

    for k in [k for k in os.environ if k.startswith("WANDB_")]:
        monkeypatch.delenv(k)
    for k, v in {**_wandb_env(tmp_path), "WANDB_DIR": str(tmp_path / "not-used")}.items():
        monkeypatch.setenv(k, v)
    spec = RunSpec(env="Pendulum-v1", algo="ppo", timesteps=1024, preset="sb3", out=tmp_path / "runs",
                   overrides={"n_steps": 128, "n_epochs": 1}, eval_freq=256, eval_episodes=1, progress=False,
                   track="wandb", tracking_uri=str(tmp_path / "store"))
    try:
        result = train(spec, on_eval=lambda steps, returns: steps < 256)  # tuning's pruning stops it at 256
    finally:
        wandb.teardown()  # this process's wandb service; the command line's ends with its process
    assert _gone(os.getpid()) == []
    tracking = result.manifest["tracking"]
    wandb_run = tmp_path / "store" / "wandb" / Path(tracking["dir"]).name  # --tracking-uri beats $WANDB_DIR
    assert result.manifest["status"] == "stopped" and not (tmp_path / "not-used").exists()
    records = _records(wandb_run)
    assert [h["_step"] for h in _history(records)] == [0, 256] and _one(records, "exit").exit_code == 0
    assert json.loads((wandb_run / "files" / "manifest.json").read_text())["status"] == "stopped"


def test_track_wandb_without_wandb_is_one_error_line_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from bench.cli import main

    monkeypatch.setitem(sys.modules, "wandb", None)  # `import wandb` fails, find_spec finds nothing
    assert main(["train", *TRAIN, "--timesteps", "64", "--out", str(tmp_path / "r"), "--track", "wandb"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "error: --track wandb needs wandb; install it with `pip install wandb` (or `pip install -e .[wandb]`)"]
    assert not (tmp_path / "r").exists()


def test_wandb_tracking_arguments_are_checked_before_anything_is_written(tmp_path):
    pytest.importorskip("wandb")
    import bench.config
    from bench.track import TRACKERS, WandbTracker, check_tracking, wandb_dir

    assert tuple(TRACKERS) == bench.config.TRACKERS == ("mlflow", "wandb") and TRACKERS["wandb"] is WandbTracker
    with pytest.raises(UserError, match=r"^tracking_uri needs track mlflow or track wandb; add one or leave"):
        check_tracking(RunSpec(env="Pendulum-v1", algo="ppo", out=tmp_path, tracking_uri="x"))
    with pytest.raises(UserError, match=r"tracking_uri 'http://host' is a URI; with track wandb it is the folder"):
        check_tracking(RunSpec(env="Pendulum-v1", algo="ppo", out=tmp_path, track="wandb", tracking_uri="http://host"))
    (tmp_path / "afile").write_text("")
    with pytest.raises(UserError, match=r"choose a writable tracking_uri$"):
        check_tracking(RunSpec(env="Pendulum-v1", algo="ppo", out=tmp_path, track="wandb",
                               tracking_uri=str(tmp_path / "afile")))
    assert wandb_dir(str(tmp_path / "d")) == (tmp_path / "d").resolve()
