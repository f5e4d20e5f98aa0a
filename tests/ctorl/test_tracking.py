"""bench.ctorl.tracking: the pilot's tracking measurement on a tiny trained v2 run."""

import json

import pandas as pd
import pytest

from bench.cli import main
from bench.ctorl.tracking import main as tracking_main

SMOKE = ["--set", "n_envs=1", "--set", "n_steps=64", "--set", "batch_size=64", "--set", "n_epochs=1",
         "--set", "net_arch=[16]"]


def test_tracking_summary_is_the_mean_over_imitated_steps(tmp_path, capsys):
    assert main(["train", "--algo", "cto-rl", "--env", "LaikagoJumpUp-v0", "--timesteps", "128", *SMOKE,
                 "--set", "reset_height=0.4", "--set", "reset_x=0.0", "--eval-freq", "0", "--quiet",
                 "--out", str(tmp_path / "runs")]) == 0
    run = tmp_path / "runs" / "LaikagoJumpUp-v0" / "cto-rl" / "seed0"
    assert tracking_main(["--run", str(run), "--episodes", "3", "--out", str(tmp_path / "tr")]) == 0
    rows = pd.read_csv(tmp_path / "tr" / "tracking.csv")
    s = json.loads((tmp_path / "tr" / "summary.json").read_text())
    assert len(rows) == 3 and s["episodes"] == 3 and s["steps"] == 128 and s["height"] == 0.4
    # x = 0: the env starts the robot at the reference's start, so every episode imitates from step 1
    assert (rows["imitating_steps"] >= 1).all() and (rows["imitating_steps"] <= rows["ref_length"] + 1).all()
    assert s["r_imi_while_imitating"] == pytest.approx(rows["r_imi_sum"].sum() / rows["imitating_steps"].sum())
    assert 0.0 <= s["r_imi_while_imitating"] <= 1.0
    assert s["success_rate"] == rows["is_success"].mean() and s["imitating_steps"] == rows["imitating_steps"].sum()
    assert s["tracking_failures"] == int((rows["tracking_failed_at"] >= 0).sum())
    # the open-loop baseline: the noise-free start replays the reference exactly (r_imi 1, success)
    assert tracking_main(["--run", str(run), "--episodes", "1", "--noise", "0", "--open-loop",
                          "--out", str(tmp_path / "ol")]) == 0
    ol = json.loads((tmp_path / "ol" / "summary.json").read_text())
    assert ol["open_loop"] and ol["success_rate"] == 1.0 and ol["tracking_failures"] == 0
    assert ol["r_imi_while_imitating"] == pytest.approx(1.0, abs=1e-12) and ol["imitating_steps"] == 53
    ol_rows = pd.read_csv(tmp_path / "ol" / "tracking.csv")
    assert ol_rows.loc[0, "vx_minus_ref"] == 0.0 and ol_rows.loc[0, "dx_end"] == 0.0
    # a run that is still training: one error line without --checkpoint, and no checkpoint yet
    capsys.readouterr()
    m = json.loads((run / "manifest.json").read_text())
    (run / "manifest.json").write_text(json.dumps({**m, "status": "running"}))
    assert tracking_main(["--run", str(run), "--out", str(tmp_path / "tr2")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "pass --checkpoint" in err and "\n" not in err
    assert not (tmp_path / "tr2").exists()


def test_open_loop_of_a_residual_run_replays_the_reference_once_and_action_noise_degrades_it(tmp_path):
    assert main(["train", "--algo", "cto-rl", "--env", "LaikagoJumpUp-v0", "--timesteps", "64", *SMOKE,
                 "--set", "residual=true", "--set", "residual_scale=0.1", "--set", "reset_x=0.0",
                 "--eval-freq", "0", "--quiet", "--out", str(tmp_path / "runs")]) == 0
    run = tmp_path / "runs" / "LaikagoJumpUp-v0" / "cto-rl" / "seed0"
    common = ["--run", str(run), "--height", "0.4", "--episodes", "2", "--noise", "0", "--open-loop"]
    assert tracking_main([*common, "--out", str(tmp_path / "ol")]) == 0
    ol = json.loads((tmp_path / "ol" / "summary.json").read_text())
    # the wrapper adds the reference's action itself: zeros replay it exactly (stored + reference would not)
    assert ol["r_imi_while_imitating"] == pytest.approx(1.0, abs=1e-12) and ol["success_rate"] == 1.0
    assert ol["action_noise"] == 0.0
    for out in ("n1", "n2"):
        assert tracking_main([*common, "--action-noise", "0.3", "--out", str(tmp_path / out)]) == 0
    n1, n2 = (pd.read_csv(tmp_path / o / "tracking.csv") for o in ("n1", "n2"))
    pd.testing.assert_frame_equal(n1, n2)  # seeded per episode
    assert n1["r_imi_mean"].max() < 0.9  # 0.3 rad-scale noise every step leaves the reference
    assert tracking_main([*common, "--action-noise", "-1", "--out", str(tmp_path / "bad")]) == 2
    assert not (tmp_path / "bad").exists()
