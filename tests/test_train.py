"""bench train: run folders, evaluation curve, checkpoints, resume, stop, divergence."""

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bench.config import RunSpec
from bench.errors import CommandFailed, UserError
from bench.grid.pool import parse_seeds
from bench.train import Diverged, train

PPO_SMALL = {"n_steps": 128, "batch_size": 64, "n_epochs": 2, "net_arch": [16], "normalize": True}


def _spec(tmp_path, **kw):
    base = dict(env="ToyTarget-v0", algo="ppo", seed=0, timesteps=512, out=tmp_path / "runs",
                overrides=dict(PPO_SMALL), eval_freq=256, eval_episodes=3, progress=False)
    base.update(kw)
    return RunSpec(**base)


def test_run_folder_contents(tmp_path):
    from stable_baselines3 import PPO

    result = train(_spec(tmp_path))
    rd = result.run_dir
    assert rd == tmp_path / "runs" / "ToyTarget-v0" / "ppo" / "seed0"
    for name in ("manifest.json", "eval.csv", "monitor.csv", "model.zip", "vecnormalize.pkl",
                 "checkpoints/model.zip", "checkpoints/vecnormalize.pkl"):
        assert (rd / name).is_file(), name
    m = json.loads((rd / "manifest.json").read_text())
    assert m["status"] == "complete" and m["steps_done"] == 512 and m["timesteps"] == 512
    assert m["hyperparams"]["n_steps"] == 128 and m["hyperparams"]["gamma"] == 0.99
    assert m["eval_seed"] == 10_000 and m["eval_episodes"] == 3
    for key in ("versions", "git_commit", "host", "started", "finished", "wall_time_s", "steps_per_s"):
        assert key in m, key
    assert m["versions"]["stable-baselines3"].startswith("2.") and m["steps_per_s"] > 0
    ev = pd.read_csv(rd / "eval.csv")
    assert list(ev.columns) == ["timesteps", "episode", "return", "length", "is_success"]  # ToyTarget reports it
    assert sorted(ev["timesteps"].unique()) == [0, 256, 512]
    assert (ev.groupby("timesteps").size() == 3).all() and (ev["length"] == 20).all()
    mon = pd.read_csv(rd / "monitor.csv", skiprows=1)
    assert mon["l"].sum() == 500 and len(mon) == 25  # 25 finished 20-step episodes in 512 steps
    model = PPO.load(rd / "model.zip", device="cpu")  # plain SB3 loads it
    assert model.num_timesteps == 512
    # the step-0 evaluation produced real (finite) returns
    ev0 = ev[ev["timesteps"] == 0]["return"].to_numpy()
    assert np.isfinite(ev0).all()


def test_existing_folder_needs_resume_or_force(tmp_path):
    train(_spec(tmp_path, eval_freq=0))
    with pytest.raises(UserError, match=r"already exists \(status complete, 512/512 steps\); pass resume with a "
                                        r"larger timesteps to extend it, or force to delete it and start again"):
        train(_spec(tmp_path, eval_freq=0))
    again = train(_spec(tmp_path, eval_freq=0, force=True))
    assert again.manifest["status"] == "complete"


def test_extend_gives_same_step_count_as_uninterrupted(tmp_path):
    straight = train(_spec(tmp_path / "a", timesteps=1000))
    first = train(_spec(tmp_path / "b", timesteps=400))
    assert first.manifest["steps_done"] == 512  # rounded up to whole rollouts of 128
    extended = train(_spec(tmp_path / "b", timesteps=1000, resume=True))
    assert extended.manifest["steps_done"] == straight.manifest["steps_done"] == 1024
    assert len(extended.manifest["sessions"]) == 2
    ev = pd.read_csv(extended.run_dir / "eval.csv")
    assert ev["timesteps"].max() == 1024 and ev["timesteps"].is_monotonic_increasing


def test_interrupted_run_resumes_from_checkpoint(tmp_path):
    def boom(step, returns):
        if step >= 512:
            raise KeyboardInterrupt

    spec = _spec(tmp_path, timesteps=1024, checkpoint_freq=256)
    with pytest.raises(KeyboardInterrupt):
        train(spec, on_eval=boom)
    m = json.loads((tmp_path / "runs/ToyTarget-v0/ppo/seed0/manifest.json").read_text())
    assert m["status"] == "interrupted" and m["checkpoint_steps"] == 256  # the last rollout start past a multiple of 256
    with pytest.raises(UserError, match="pass resume to continue it from its checkpoint at 256 steps, or force"):
        train(_spec(tmp_path, timesteps=1024, checkpoint_freq=256))
    resumed = train(_spec(tmp_path, timesteps=1024, checkpoint_freq=256, resume=True))
    assert resumed.manifest["status"] == "complete" and resumed.manifest["steps_done"] == 1024
    ev = pd.read_csv(resumed.run_dir / "eval.csv")
    assert ev.groupby("timesteps").size().max() == 3  # no duplicated evaluations


def test_resume_with_other_hyperparameters_is_refused(tmp_path):
    train(_spec(tmp_path, eval_freq=0))
    changed = dict(PPO_SMALL, n_epochs=3)
    with pytest.raises(UserError, match="hyperparameter 'n_epochs' was 2, now 3"):
        train(_spec(tmp_path, eval_freq=0, overrides=changed, timesteps=1024, resume=True))


def test_on_eval_false_stops_early(tmp_path):
    seen = []

    def stop_at_256(step, returns):
        seen.append((step, len(returns)))
        return step < 256

    result = train(_spec(tmp_path, timesteps=2048), on_eval=stop_at_256)
    assert result.stopped and result.manifest["status"] == "stopped"
    assert seen == [(0, 3), (256, 3)] and result.manifest["steps_done"] < 2048


def test_nan_raises_diverged_and_marks_failed(tmp_path):
    spec = _spec(tmp_path, env="ToyNaN-v0", eval_freq=100, timesteps=512, overrides={"n_steps": 64,
                 "batch_size": 64, "net_arch": [8]})
    with pytest.raises(Diverged):
        train(spec)
    m = json.loads((tmp_path / "runs/ToyNaN-v0/ppo/seed0/manifest.json").read_text())
    assert m["status"] == "failed" and m["error"].startswith("diverged")


@pytest.mark.parametrize("bad, message", [
    ({"timesteps": 0}, "timesteps must be a positive integer, got 0"),
    ({"env": "Hoper-v5"}, "unknown environment 'Hoper-v5': did you mean Hopper-v5"),
    ({"algo": "ppo2"}, "unknown algorithm 'ppo2': did you mean ppo"),
    ({"eval_episodes": 0}, "eval_episodes must be positive"),
])
def test_bad_input_writes_nothing(tmp_path, bad, message):
    with pytest.raises(UserError, match=message.replace("(", r"\(")):
        train(_spec(tmp_path, **bad))
    assert not (tmp_path / "runs").exists()


def test_unwritable_output(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(UserError, match="cannot write to output folder .*choose a writable out"):
        train(_spec(tmp_path, out=blocker / "runs"))


def test_parse_seeds():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3,1,1") == [1, 3]
    with pytest.raises(UserError, match="seeds must look like"):
        parse_seeds("a-b")


def _manifest(rd):
    return json.loads((rd / "manifest.json").read_text())


def test_default_out_is_under_output_root(tmp_path, monkeypatch):
    monkeypatch.setenv("BENCH_HOME", str(tmp_path / "home"))
    spec = RunSpec(env="ToyTarget-v0", algo="ppo")
    assert spec.out == tmp_path / "home" / "results"
    monkeypatch.delenv("BENCH_HOME")
    assert RunSpec(env="ToyTarget-v0", algo="ppo").out == Path("runs") / "results"


def test_resume_of_complete_run_is_a_no_op_with_or_without_checkpoints(tmp_path, capsys):
    import shutil

    first = train(_spec(tmp_path, timesteps=400, eval_freq=0))
    assert first.manifest["steps_done"] == 512  # 4 rollouts of 128
    before = (first.run_dir / "manifest.json").read_text()
    again = train(_spec(tmp_path, timesteps=400, eval_freq=0, resume=True))
    assert "already complete at 512 steps" in capsys.readouterr().out
    assert again.manifest["steps_done"] == 512
    shutil.rmtree(first.run_dir / "checkpoints")
    train(_spec(tmp_path, timesteps=512, eval_freq=0, resume=True))  # the budget itself: also nothing to do
    assert (first.run_dir / "manifest.json").read_text() == before
    with pytest.raises(UserError, match="it already has 512; pass timesteps >= 512"):
        train(_spec(tmp_path, timesteps=300, eval_freq=0, resume=True))  # 300 rounds to 384 < 512
    with pytest.raises(UserError, match=r"before its first checkpoint .*force starts it again from step 0"):
        train(_spec(tmp_path, timesteps=1024, eval_freq=0, resume=True))


@pytest.mark.parametrize("kw, message", [
    ({"checkpoint_freq": -1}, "checkpoint_freq must be >= 1 step (0 turns step checkpoints off), got -1"),
    ({"checkpoint_minutes": float("nan")}, "checkpoint_minutes must be a finite number >= 0"),
    ({"overrides": {"n_steps": -1}}, "hyperparameter 'n_steps' (--set) = -1 is out of range; use a value in [1, inf)"),
    ({"overrides": {"n_steps": 0}}, "'n_steps' (--set) = 0 is out of range"),
    ({"overrides": {"batch_size": 0}}, "'batch_size' (--set) = 0 is out of range"),
    ({"overrides": {"n_epochs": -1}}, "'n_epochs' (--set) = -1 is out of range"),
    ({"overrides": {"learning_rate": "nan"}}, "'learning_rate' (--set) = nan is not a finite number; use a value in (0, inf)"),
    ({"overrides": {"learning_rate": -1}}, "'learning_rate' (--set) = -1.0 is out of range; use a value in (0, inf)"),
    ({"overrides": {"gamma": 5}}, "'gamma' (--set) = 5.0 is out of range; use a value in [0, 1]"),
    ({"overrides": {"ent_coef": -0.1}}, "'ent_coef' (--set) = -0.1 is out of range; use a value in [0, inf)"),
    ({"overrides": {"clip_range": 0}}, "'clip_range' (--set) = 0.0 is out of range; use a value in (0, inf)"),
])
def test_bad_ranges_write_nothing(tmp_path, kw, message):
    with pytest.raises(UserError, match=re.escape(message)):
        train(_spec(tmp_path, **kw))
    assert not (tmp_path / "runs").exists()


def test_tune_best_file_with_nan_learning_rate(tmp_path):
    best = tmp_path / "best.yaml"
    best.write_text("study: x\nhyperparams:\n  learning_rate: .nan\n")
    with pytest.raises(UserError, match=r"'learning_rate' \(.*best.yaml\) = nan is not a finite number"):
        train(_spec(tmp_path, hyperparams_file=best))
    assert not (tmp_path / "runs").exists()


def test_model_that_fails_to_build_leaves_no_folder(tmp_path):
    # PPO asserts batch_size > 1 when it normalises advantages: in range, but the class refuses it
    with pytest.raises(UserError, match=r"cannot build ppo on ToyTarget-v0: AssertionError.*fix the hyperparameters"):
        train(_spec(tmp_path, overrides=dict(PPO_SMALL, batch_size=1)))
    assert not (tmp_path / "runs").exists()


def test_failed_build_keeps_a_sibling_run_made_meanwhile(tmp_path, monkeypatch):
    """Two seeds of a grid start together in a new --out: both find runs/ToyTarget-v0 missing.
    When one's build fails (or is interrupted, as a SIGTERM during start-up does), it removes its
    own folder and the parents only if they are empty: the other seed's run, made in the same
    parents meanwhile, stays (bug: the whole runs/ tree was deleted, manifest and all)."""
    import bench.train as train_mod

    sibling = tmp_path / "runs" / "ToyTarget-v0" / "ppo" / "seed1"

    def build_while_a_sibling_starts(*args, **kwargs):
        sibling.mkdir(parents=True)
        (sibling / "manifest.json").write_text('{"status": "running"}')
        raise KeyboardInterrupt("signal 15")

    monkeypatch.setattr(train_mod, "_build", build_while_a_sibling_starts)
    with pytest.raises(KeyboardInterrupt):
        train(_spec(tmp_path))
    assert (sibling / "manifest.json").read_text() == '{"status": "running"}'
    assert sorted(p.name for p in sibling.parent.iterdir()) == ["seed1"]  # seed0's folder is gone


def test_checkpoint_freq_zero_turns_step_checkpoints_off(tmp_path):
    result = train(_spec(tmp_path, checkpoint_freq=0, checkpoint_minutes=0, eval_freq=0))
    assert result.manifest["status"] == "complete" and result.manifest["checkpoint_freq"] == 0
    assert (result.run_dir / "checkpoints" / "model.zip").is_file()  # the final one


def test_rollout_checkpoint_on_steps_and_clock():
    from bench.callbacks import RolloutCheckpoint

    saved, now = [], [0.0]

    class Model:
        num_timesteps = 0

    cb = RolloutCheckpoint(lambda: saved.append(cb.num_timesteps), every_steps=1000, every_seconds=60,
                           start_steps=0, clock=lambda: now[0])
    cb.model = Model()
    for steps, t in [(100, 10), (200, 61), (300, 100), (1000, 110), (1100, 171), (1100, 300)]:
        cb.num_timesteps, now[0] = steps, t
        cb.on_rollout_start()
    assert saved == [200, 1000, 1100]  # clock at 61 s, steps at 1000, clock again 61 s after 1000


def test_killed_run_keeps_session_and_resumes_without_repeating_monitor_steps(tmp_path):
    def boom(step, returns):
        if step >= 512:
            raise KeyboardInterrupt

    # no step checkpoints: only the wall clock (every 6 ms) makes the early kill resumable
    kw = dict(timesteps=1024, checkpoint_freq=0, checkpoint_minutes=1e-4)
    with pytest.raises(KeyboardInterrupt):
        train(_spec(tmp_path, **kw), on_eval=boom)
    rd = tmp_path / "runs/ToyTarget-v0/ppo/seed0"
    m = _manifest(rd)
    ckpt = m["checkpoint_steps"]
    assert m["status"] == "interrupted" and 0 < ckpt <= 512 and ckpt % 128 == 0
    assert [s["status"] for s in m["sessions"]] == ["interrupted"]
    mon = pd.read_csv(rd / "monitor.csv", skiprows=1)
    assert mon["l"].sum() > ckpt  # episodes after the checkpoint were logged before the kill
    resumed = train(_spec(tmp_path, resume=True, **kw))
    assert [s["status"] for s in resumed.manifest["sessions"]] == ["interrupted", "complete"]
    assert resumed.manifest["sessions"][1]["from_steps"] == ckpt
    mon = pd.read_csv(rd / "monitor.csv", skiprows=1)
    # 20-step episodes: those finished by the checkpoint, then those of the resumed session
    assert len(mon) == ckpt // 20 + (1024 - ckpt) // 20 and (mon["l"] == 20).all()


def test_off_policy_checkpoint_stores_filled_buffer_and_resumes_it(tmp_path):
    from stable_baselines3 import SAC

    from bench.replay import REPLAY_BUFFER, load_replay_buffer

    over = {"learning_starts": 50, "batch_size": 16, "buffer_size": 200_000, "net_arch": [8]}
    spec = dict(env="Pendulum-v1", algo="sac", timesteps=150, overrides=over, eval_freq=0)
    first = train(_spec(tmp_path, **spec))
    path = first.run_dir / "checkpoints" / REPLAY_BUFFER
    # 150 transitions of 3+3+1 obs/action floats (+reward, done, timeout): a few kB, not 200k rows
    assert path.stat().st_size < 20_000
    with np.load(path) as data:
        assert int(data["__pos"]) == 150 and data["observations"].shape == (150, 1, 3)
        obs_150 = data["observations"].copy()
    fresh = SAC("MlpPolicy", "Pendulum-v1", buffer_size=200_000, device="cpu")
    load_replay_buffer(fresh.replay_buffer, path)
    assert fresh.replay_buffer.pos == 150 and not fresh.replay_buffer.full
    np.testing.assert_array_equal(fresh.replay_buffer.observations[:150], obs_150)
    assert not fresh.replay_buffer.observations[150:].any()
    resumed = train(_spec(tmp_path, **{**spec, "timesteps": 300}, resume=True))
    assert resumed.manifest["steps_done"] == 300
    with np.load(path) as data:
        assert int(data["__pos"]) == 300
        np.testing.assert_array_equal(data["observations"][:150], obs_150)  # the resumed run kept them


def test_budget_below_learning_starts_warns(tmp_path):
    over = {"learning_starts": 500, "batch_size": 16, "buffer_size": 1000, "net_arch": [8]}
    from bench.errors import BenchWarning

    with pytest.warns(BenchWarning, match="--timesteps 100 <= learning_starts 500: sac will make no gradient step"):
        train(_spec(tmp_path, env="Pendulum-v1", algo="sac", timesteps=100, overrides=over, eval_freq=0))


def test_tensorboard_without_package_is_one_line_error(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "tensorboard" else real(name, *a))
    with pytest.raises(UserError, match=r"tensorboard needs the TensorBoard package; install it with "
                                        r"`pip install tensorboard`"):
        train(_spec(tmp_path, tensorboard=True))
    assert not (tmp_path / "runs" / "ToyTarget-v0").exists()


def test_manifest_records_cpu_model_and_instruction_sets(tmp_path):
    from bench.provenance import cpu_info

    fake = ("processor\t: 0\nmodel name\t: Fake CPU 9000\nflags\t\t: fpu sse sse2 avx avx2 avx512f fma ht\n"
            "processor\t: 1\nmodel name\t: Fake CPU 9000\nflags\t\t: fpu sse\n")
    info = cpu_info(fake)
    assert info["cpu_model"] == "Fake CPU 9000"
    assert info["cpu_simd_flags"] == ["avx", "avx2", "avx512f", "fma", "sse", "sse2"]  # first core, SIMD only
    arm = cpu_info("processor\t: 0\nFeatures\t: fp asimd evtstrm aes sve\n")
    assert arm["cpu_simd_flags"] == ["asimd", "sve"]
    m = train(_spec(tmp_path, eval_freq=0)).manifest
    assert set(m["host"]) >= {"cpu_model", "cpu_simd_flags", "torch_cpu_capability", "platform"}
    assert isinstance(m["host"]["cpu_simd_flags"], list)


def test_same_spec_twice_is_bit_identical_on_one_machine(tmp_path):
    """What the README promises as bit-reproducible: same machine, versions, threads and seed."""
    import torch
    from stable_baselines3 import PPO

    a = train(_spec(tmp_path / "a"))
    b = train(_spec(tmp_path / "b"))
    assert (a.run_dir / "eval.csv").read_text() == (b.run_dir / "eval.csv").read_text()
    pa = PPO.load(a.run_dir / "model.zip", device="cpu").policy.state_dict()
    pb = PPO.load(b.run_dir / "model.zip", device="cpu").policy.state_dict()
    assert all(torch.equal(pa[k], pb[k]) for k in pa)


def test_tensorboard_event_files_in_the_run_folder(tmp_path):
    pytest.importorskip("tensorboard")
    result = train(_spec(tmp_path, tensorboard=True, eval_freq=0))
    events = list((result.run_dir / "tensorboard").rglob("events.out.tfevents.*"))
    assert len(events) == 1 and events[0].stat().st_size > 0


@pytest.mark.slow
def test_sigkilled_run_keeps_its_session_and_resumes(tmp_path):
    """A hard kill cannot close its session: the next --resume records it as killed."""
    import os
    import signal
    import subprocess
    import sys
    import time

    rd = tmp_path / "r" / "Pendulum-v1" / "a2c" / "seed0"
    cmd = [sys.executable, "-m", "bench", "train", "--env", "Pendulum-v1", "--algo", "a2c", "--timesteps",
           "1000000", "--eval-freq", "0", "--quiet", "--set", "net_arch=[8]", "--checkpoint-freq", "0",
           "--checkpoint-minutes", "0.002", "--out", str(tmp_path / "r")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            time.sleep(0.2)
            try:
                if _manifest(rd).get("checkpoint_steps", 0) > 0:
                    break
            except (OSError, ValueError):
                pass
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    m = _manifest(rd)
    assert m["status"] == "running" and m["session"]["from_steps"] == 0 and m["sessions"] == []
    ckpt = m["checkpoint_steps"]
    budget = ckpt + 100
    resumed = train(RunSpec(env="Pendulum-v1", algo="a2c", timesteps=budget, out=tmp_path / "r", eval_freq=0,
                            overrides={"net_arch": [8]}, resume=True, progress=False))
    s = resumed.manifest["sessions"]
    assert [x["status"] for x in s] == ["killed", "complete"]
    assert s[0]["steps"] == ckpt and s[1]["from_steps"] == ckpt and "session" not in resumed.manifest


# ------------------------------------------------------------------ issue 32's smaller items
@pytest.mark.parametrize("threads", [0, -2])
def test_threads_below_one_are_refused_not_recorded_falsely(tmp_path, threads):
    """--threads 0 ran one thread and recorded 0."""
    with pytest.raises(UserError, match=rf"torch_threads must be an integer >= 1 .*got {threads}"):
        train(_spec(tmp_path, torch_threads=threads))
    assert not (tmp_path / "runs").exists()


def test_corrupt_checkpoint_on_resume_says_so_and_points_at_force(tmp_path):
    """It said "fix the hyperparameters or the env"."""
    def stop(step, returns):
        return step < 256

    train(_spec(tmp_path, timesteps=1024), on_eval=stop)
    rd = tmp_path / "runs/ToyTarget-v0/ppo/seed0"
    (rd / "checkpoints" / "model.zip").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(UserError, match=r"its checkpoint checkpoints/model.zip does not load \(.*\), so the "
                                        r"checkpoint is corrupt; pass force instead of resume") as err:
        train(_spec(tmp_path, timesteps=1024, resume=True))
    assert "hyperparameters" not in str(err.value)
    assert _manifest(rd)["status"] == "stopped"  # the run folder is left as it was


def test_full_disk_marks_the_manifest_failed_and_says_so_in_one_line(tmp_path, monkeypatch):
    """A full disk left the manifest `running` (and an OSError traceback): the checkpoint write
    fails, the temporary copy of the manifest cannot be written either, the manifest is rewritten
    in place as failed with the reason."""
    import errno

    import bench.train as train_mod

    real_write = train_mod.atomic_write_json
    full = {"on": False}

    def write(path, data):
        if full["on"]:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real_write(path, data)

    def save_fails(self, path, *a, **k):
        full["on"] = True  # the disk fills during the first checkpoint
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    from stable_baselines3 import PPO

    monkeypatch.setattr(train_mod, "atomic_write_json", write)
    monkeypatch.setattr(PPO, "save", save_fails)
    with pytest.raises(CommandFailed, match=r"no space left on the device of '.*seed0' \(writing .*model.zip.*\); its "
                                        r"manifest says failed at its last checkpoint: free some space and pass "
                                        r"resume"):
        train(_spec(tmp_path, timesteps=1024, eval_freq=0, checkpoint_freq=256))
    m = _manifest(tmp_path / "runs/ToyTarget-v0/ppo/seed0")
    assert m["status"] == "failed" and "No space left on device" in m["error"] and "session" not in m
    assert m["sessions"][-1]["status"] == "failed" and m["checkpoint_steps"] == 0


def test_manifest_records_cloudpickle_version(tmp_path):
    import cloudpickle

    m = train(_spec(tmp_path, timesteps=128, eval_freq=0)).manifest
    assert m["versions"]["cloudpickle"] == cloudpickle.__version__


def test_untracked_files_under_the_packages_make_the_tree_dirty(tmp_path):
    """An untracked preset used by a grid left `dirty: false`."""
    import subprocess

    from bench.provenance import git_commit

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "a.py").write_text("x = 1\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    assert not git_commit(tmp_path).endswith("-dirty")
    (tmp_path / "notes.txt").write_text("outside the packages: not part of what runs\n")
    assert not git_commit(tmp_path).endswith("-dirty")
    (tmp_path / "bench" / "hyperparams").mkdir()
    (tmp_path / "bench" / "hyperparams" / "mine.yaml").write_text("envs: {}\n")
    assert git_commit(tmp_path).endswith("-dirty")
