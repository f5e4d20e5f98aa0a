"""bench train: run folders, evaluation curve, checkpoints, resume, stop, divergence."""

import json

import numpy as np
import pandas as pd
import pytest

from bench.config import RunSpec
from bench.errors import UserError
from bench.train import Diverged, parse_seeds, train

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
    assert list(ev.columns) == ["timesteps", "episode", "return", "length"]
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
    with pytest.raises(UserError, match=r"already exists \(status complete, 512/512 steps\); pass --resume"):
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
    ({"timesteps": 0}, "--timesteps must be a positive integer, got 0"),
    ({"env": "Hoper-v5"}, "unknown environment 'Hoper-v5': did you mean Hopper-v5"),
    ({"algo": "ppo2"}, "unknown algorithm 'ppo2': did you mean ppo"),
    ({"eval_episodes": 0}, "--eval-episodes must be positive"),
])
def test_bad_input_writes_nothing(tmp_path, bad, message):
    with pytest.raises(UserError, match=message.replace("(", r"\(")):
        train(_spec(tmp_path, **bad))
    assert not (tmp_path / "runs").exists()


def test_unwritable_output(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(UserError, match="cannot write to output folder .*choose a writable --out"):
        train(_spec(tmp_path, out=blocker / "runs"))


def test_parse_seeds():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3,1,1") == [1, 3]
    with pytest.raises(UserError, match="--seeds must look like"):
        parse_seeds("a-b")
