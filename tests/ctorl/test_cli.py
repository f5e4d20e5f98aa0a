"""cto-rl through the CLI: smoke training on both tasks, plain PPO.load, evaluate rebuilds the
wrapper from the manifest, one-line errors before anything is written."""

import json
import shutil

import pandas as pd
import pytest

from bench.cli import main
from bench.ctorl import BUFFER_DIR

SMOKE = ["--set", "n_envs=1", "--set", "n_steps=64", "--set", "batch_size=64", "--set", "n_epochs=1",
         "--set", "net_arch=[16]"]


def _train(tmp_path, env, *extra):
    return main(["train", "--algo", "cto-rl", "--env", env, "--timesteps", "128", *SMOKE, "--eval-freq", "128",
                 "--eval-episodes", "1", "--quiet", "--out", str(tmp_path / "runs"), *extra])


@pytest.mark.parametrize("env", ["LaikagoJumpUp-v0", "LaikagoHurdle-v0"])
def test_smoke_train_loads_with_plain_ppo_and_evaluates(tmp_path, env):
    from stable_baselines3 import PPO

    assert _train(tmp_path, env, "--set", "w_imi=0.25") == 0
    run = tmp_path / "runs" / env / "cto-rl" / "seed0"
    m = json.loads((run / "manifest.json").read_text())
    assert m["status"] == "complete" and m["algo_class"] == "stable_baselines3:PPO"
    assert m["hyperparams"]["w_imi"] == 0.25 and m["hyperparams"]["buffer"] is None
    assert m["hyperparams"]["imitation"] == "v2"  # the default for new runs
    model = PPO.load(run / "model.zip", device="cpu")
    assert model.observation_space.shape == (55 + 2 + 3 * 19,) and model.num_timesteps == m["steps_done"]
    ev = pd.read_csv(run / "eval.csv")
    assert list(ev["timesteps"]) == [0, m["steps_done"]]
    if env != "LaikagoJumpUp-v0":
        return
    # bench evaluate rebuilds the v2 wrapper from the manifest (a 55- or 69-input env would fail)
    assert main(["evaluate", "--runs", str(tmp_path / "runs"), "--episodes", "1",
                 "--out", str(tmp_path / "rep")]) == 0
    eps = pd.read_csv(tmp_path / "rep" / "episodes.csv")
    assert len(eps) == 1 and set(eps["algo"]) == {"cto-rl"} and "is_success" in eps
    # speed to success against the reference's (stage 2 = 0.10 m): the untrained policy never succeeds
    from bench.ctorl.speed import main as speed_main

    assert speed_main(["--runs", str(tmp_path / "runs"), "--heights", "0.1", "--episodes", "1",
                       "--out", str(tmp_path / "speed")]) == 0
    sp = pd.read_csv(tmp_path / "speed" / "speed.csv")
    assert len(sp) == 1 and sp.loc[0, "episodes"] == 1 and sp.loc[0, "success_rate"] == 0.0
    assert sp.loc[0, "reference_speed"] == pytest.approx(1.875, abs=1e-3) and pd.isna(sp.loc[0, "ratio"])


def test_evaluate_rebuilds_the_v1_wrapper_of_a_committed_campaign_run(tmp_path):
    """A committed v0-campaign run (manifest without 'imitation', a 69-input model) still evaluates."""
    from pathlib import Path

    src = Path(__file__).parents[2] / "results/cto-rl/campaign/LaikagoJumpUp-v0/cto-rl/seed0"
    dst = tmp_path / "runs" / "LaikagoJumpUp-v0" / "cto-rl" / "seed0"
    dst.mkdir(parents=True)
    for name in ("manifest.json", "model.zip", "vecnormalize.pkl"):
        shutil.copy(src / name, dst / name)
    assert "imitation" not in json.loads((dst / "manifest.json").read_text())["hyperparams"]
    assert main(["evaluate", "--runs", str(tmp_path / "runs"), "--episodes", "2", "--report-dir", str(tmp_path / "rep")]) == 0
    eps = pd.read_csv(tmp_path / "rep" / "episodes.csv")
    assert len(eps) == 2 and set(eps["algo"]) == {"cto-rl"} and eps["length"].min() > 0


def _buffer_copy(tmp_path, task="hurdle"):
    dst = tmp_path / "buf"
    dst.mkdir()
    for ext in ("npz", "json"):
        shutil.copy(BUFFER_DIR / f"{task}.{ext}", dst / f"buffer.{ext}")
    return dst


@pytest.mark.parametrize("case, msg", [
    ("w_imi", "hyperparameter 'w_imi' must be in [0, 1], got 1.5"),
    ("clock", "hyperparameter 'clock' must be one of time, space, got 'phase'"),
    ("version", "hyperparameter 'imitation' must be one of v1, v2, got 'v3'"),
    ("v1_clock", "hyperparameter 'clock=space' is a v1 option"),
    ("future", "hyperparameter 'future' must be a non-empty list of steps >= 1, got [0, 5]"),
    ("kernel", "hyperparameter 'kernel_at_step' must be in (0, 1), got 1.0"),
    ("reset_x", "hyperparameter 'reset_x' must be in [0.0, 10.0] (the env's x range), got 12.0"),
    ("v1_key", "hyperparameter 'k_pose' is an imitation v1 option (this run uses v2); drop it or pass "
               "--set imitation=v1"),
    ("v2_key", "hyperparameter 'future' is an imitation v2 option (this run uses v1)"),
    ("missing", "not found (need buffer.npz and buffer.json)"),
    ("other_task", "is for task 'hurdle' (LaikagoHurdle-v0), not LaikagoJumpUp-v0"),
    ("corrupt", "is corrupt (checksum differs"),
    ("no_height", "lacks 'height'"),
    ("hopper", "runs only on LaikagoJumpUp-v0, LaikagoHurdle-v0, LaikagoJumpUp-v1, LaikagoHurdle-v1, not on 'Hopper-v5'"),
])
def test_bad_input_is_one_line_before_anything_is_written(tmp_path, capsys, case, msg):
    env, extra = "LaikagoJumpUp-v0", []
    if case == "w_imi":
        extra = ["--set", "w_imi=1.5"]
    elif case == "clock":
        extra = ["--set", "clock=phase"]
    elif case == "v1_key":
        extra = ["--set", "k_pose=2.0"]
    elif case == "v2_key":
        extra = ["--set", "imitation=v1", "--set", "future=[2]"]
    elif case in ("version", "v1_clock", "future", "kernel", "reset_x"):
        extra = ["--set", {"version": "imitation=v3", "v1_clock": "clock=space", "future": "future=[0,5]",
                           "kernel": "kernel_at_step=1.0", "reset_x": "reset_x=12"}[case]]
    elif case == "missing":
        extra = ["--set", f"buffer={tmp_path / 'nowhere'}"]
    elif case == "other_task":
        extra = ["--set", f"buffer={_buffer_copy(tmp_path)}"]
    elif case == "corrupt":
        buf = _buffer_copy(tmp_path, "jump_up")
        data = bytearray((buf / "buffer.npz").read_bytes())
        data[1000] ^= 0xFF
        (buf / "buffer.npz").write_bytes(bytes(data))
        extra = ["--set", f"buffer={buf}"]
    elif case == "no_height":
        buf = _buffer_copy(tmp_path, "jump_up")
        man = json.loads((buf / "buffer.json").read_text())
        del man["stages"][3]["height"]
        (buf / "buffer.json").write_text(json.dumps(man))
        extra = ["--set", f"buffer={buf}"]
    elif case == "hopper":
        env = "Hopper-v5"
    assert _train(tmp_path, env, *extra) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and msg in err and "\n" not in err
    assert not (tmp_path / "runs").exists()
