"""Running starts harvested from a policy (bench/cto/harvest.py) and CTO from them (bench/cto/running.py)."""

import json
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.cto.trajectory import Parametrisation, knots_to_actions

ROOT = Path(__file__).resolve().parents[2]
PPO = ROOT / "results/cto-rl-v2/pilot-ppo-aids/LaikagoJumpUp-v1/ppo/seed0"


@pytest.fixture(scope="module")
def policy():
    from bench.evaluate import load_run

    return load_run(PPO)


def _env():
    from bench.registry import get_env

    return get_env("LaikagoJumpUp-v1").make()


@pytest.mark.parametrize("cto_x, tol", [(3.0, 0.0), (0.0, 1e-12)])
def test_restored_state_continues_the_rollout(policy, cto_x, tol):
    """A harvested state restored into a fresh env gives the original rollout's next observations:
    bit for bit in the harvest frame, to 1e-12 translated into CTO's frame (block at x = 0)."""
    from bench.cto.harvest import harvest_one, restore

    env, fresh = _env(), _env()
    r = harvest_one(policy, env, 0.25, 7, 1.0, 3.0, 5, cto_x=cto_x)
    obs, _ = env.reset(seed=7, options={"height": 0.25, "x": 3.0})  # the original rollout, again
    for _ in range(r["step"]):
        a, _ = policy.model.predict(policy.normalize(obs), deterministic=True)
        obs, *_ = env.step(a)
    assert np.array_equal(obs, r["obs"])
    o = restore(fresh, r["state"], r["warmstart"], r["prev_action"], 0.25, cto_x, r["sensordata"])
    assert np.abs(o - r["obs"]).max() <= tol
    for a in r["policy_actions"]:
        want, rw, *_ = env.step(a)
        got, rg, *_ = fresh.step(a)
        assert np.abs(got - want).max() <= tol and abs(rg - rw) <= tol
    # the stated distance: at most d, less than one control step of running closer; the block sensor agrees
    assert 1.0 - 1.2 * r["speed"] * 0.03 < r["distance"] <= 1.0
    assert abs(r["obs"][54] - r["distance"]) < 1e-12 and r["speed"] > 1.5
    assert fresh.unwrapped.current_task.near == 0.5 + cto_x


@pytest.mark.parametrize("gait, phase", [("symmetric", None), ("phase", 1.5)])
def test_fit_keyframes_recovers_a_plan(gait, phase):
    from bench.cto.running import fit_keyframes

    par = Parametrisation(20, 5, gait)
    x = np.random.default_rng(0).uniform(-0.5, 0.5, par.dim)
    if phase is not None:
        x[-1] = phase
    fit, rms = fit_keyframes(knots_to_actions(x, par), par)
    assert rms < 1e-10 and np.allclose(knots_to_actions(fit, par), knots_to_actions(x, par), atol=1e-10)
    if phase is not None:
        assert fit[-1] == phase


@pytest.fixture(scope="module")
def harvested(tmp_path_factory):
    out = tmp_path_factory.mktemp("harvest") / "h"
    from bench.cto.harvest import main as harvest_main

    assert harvest_main(["--run", str(PPO), "--heights", "0", "0.05", "--opt", "3", "--select", "2", "--val", "2",
                         "--horizon", "12", "--out", str(out)]) == 0
    return out


@pytest.mark.slow  # the harvest fixture rolls out the policy (~5 s)
def test_harvest_files(harvested):
    from bench.cto.harvest import load

    h = load(harvested)
    assert h.manifest["sets"] == {"nominal": [0, 1], "opt": [1, 4], "select": [4, 6], "val": [6, 8]}
    assert h.arrays["state"].shape[:2] == (2, 8) and h.arrays["policy_actions"].shape == (2, 8, 12, 12)
    seeds = h.arrays["reset_seed"]
    assert len(set(seeds.ravel().tolist())) == 16 and seeds[1, 1] == 10_000  # stage 1, first opt episode
    assert np.all(h.arrays["distance"] <= 1.0) and np.all(h.arrays["distance"] > 0.85)
    assert np.all(np.abs(h.arrays["state"][..., 1] - (0.5 - h.arrays["distance"])) < 1e-12)  # CTO frame
    man = json.loads((harvested / "harvest.json").read_text())
    assert man["run"].endswith("ppo/seed0") and len(man["model_sha256"]) == 64


@pytest.mark.slow  # the harvest fixture rolls out the policy (~5 s)
@pytest.mark.parametrize("base", ["fit", "policy"])
def test_cto_from_harvested_starts(harvested, tmp_path, base):
    """bench cto --starts: a schema-3 buffer whose stages replay through env.step from their stored
    start, with the rates on the harvest's select / val sets; the table recomputes the val counts.
    --start-base policy: the plan is the nominal start's policy actions plus the keyframes."""
    from bench.cto.buffer import load_buffer
    from bench.cto.harvest import load

    out = tmp_path / "cto"
    args = ["cto", "--task", "jump_up", "--env-version", "v1", "--stages", "2", "--max-height", "0.05",
            "--horizon-steps", "12", "--iterations", "1", "--popsize", "4", "--workers", "1", "--gait", "phase",
            "--perturbations", "2", "--starts", str(harvested), "--start-base", base, "--no-vanilla", "--quiet",
            "--out", str(out)]
    assert main(args) == 0
    buf = load_buffer(out / "curricular")
    assert buf.schema == 3 and buf.manifest["robustness"]["start_base"] == base
    h = load(harvested)
    for k in range(len(buf)):
        plan = knots_to_actions(buf.arrays["params"][k], Parametrisation(12, 5, "phase"))
        if base == "policy":
            plan = np.clip(plan + h.arrays["policy_actions"][k, 0], -1, 1)
        assert np.array_equal(buf.plan(k), plan)
    for k in range(len(buf)):
        rep = buf.replay(k)
        assert rep["states_match"], rep["max_state_error"]
        assert np.array_equal(buf.arrays["qpos"][k, 0, 1:], buf.arrays["start_state"][k, 2:20])
    rep = tmp_path / "rep"
    from bench.cto.running import main as table_main

    assert table_main(["--buffer", str(out / "curricular"), "--starts", str(harvested), "--reports", str(rep)]) == 0
    import pandas as pd

    df = pd.read_csv(rep / "jump_up_harvest_robustness.csv")
    assert df.trials.tolist() == [2, 2]
    assert np.allclose(df.success_rate, buf.arrays["val_rate"])


@pytest.mark.slow  # the harvest fixture rolls out the policy (~5 s)
def test_starts_errors(harvested, tmp_path, capsys):
    base = ["cto", "--task", "jump_up", "--env-version", "v1", "--stages", "1", "--max-height", "0.05",
            "--horizon-steps", "12", "--iterations", "1", "--popsize", "4", "--workers", "1", "--no-vanilla",
            "--starts", str(harvested), "--out", str(tmp_path / "o")]
    assert main(base) != 0
    assert "--starts needs --perturbations" in capsys.readouterr().err
    assert main([*base, "--perturbations", "9"]) != 0
    assert "more than the 3 opt starts" in capsys.readouterr().err
    assert main([*base[:-2], "--perturbations", "2", "--max-height", "0.1", "--out", str(tmp_path / "p")]) != 0
    assert "no starts at height 0.1" in capsys.readouterr().err
    from bench.cto.harvest import main as harvest_main

    assert harvest_main(["--run", str(tmp_path), "--heights", "0", "--out", str(tmp_path / "q")]) == 2
    assert "no final model.zip" in capsys.readouterr().err and not (tmp_path / "q").exists()
    assert harvest_main(["--run", str(PPO), "--d", "4", "--out", str(tmp_path / "q")]) == 2
    assert "--d must be in [0.05, 3] m" in capsys.readouterr().err and not (tmp_path / "q").exists()
    assert harvest_main(["--run", str(PPO), "--opt", "200", "--val", "40", "--out", str(tmp_path / "q")]) == 2
    assert "--opt + --select + --val <= 240" in capsys.readouterr().err and not (tmp_path / "q").exists()


def test_committed_gate_buffer_replays_and_feeds_the_v2_wrapper():
    """The committed schema-3 gate buffer replays bit for bit from its stored running start, and the
    v2 imitation wrapper's reference starts there: 1 m before the block, at the harvested speed."""
    from bench.cto.buffer import load_buffer
    from bench.cto.harvest import load
    from bench.ctorl.imitation_v2 import ImitationV2, ImitationV2Params
    from bench.registry import get_env

    gate = ROOT / "results/cto-v2h/jump_up/gate-0.25"
    buf, h = load_buffer(gate / "policy-200/curricular"), load(gate / "harvest")
    rep = buf.replay(0)
    assert rep["states_match"] and buf.schema == 3
    env = ImitationV2(get_env("LaikagoJumpUp-v1").make(), buf, ImitationV2Params(rsi=False), training=False)
    env.reset(seed=0, options={"height": 0.25, "x": 3.0})
    assert env.ref.pos[0, 0] == pytest.approx(-h.arrays["distance"][0, 0], abs=1e-12)
    assert env.ref.vel[0, 0] == pytest.approx(h.arrays["speed"][0, 0], abs=1e-12) and env.ref.vel[0, 0] > 1.5
    assert env.clock == -1  # standing 3.5 m away: not yet handed over


def test_robust_runs_written_before_running_starts_still_resume():
    """The committed pass-3 settings (a robust run without --starts) equal what this code asks for,
    so an interrupted run of that kind resumes; --starts adds its two keys."""
    from bench.cto.optimize import CTOConfig
    from bench.io import read_json

    have = read_json(ROOT / "results/cto-v2/jump_up/pass3/curricular/settings.json")
    cfg = CTOConfig(**{k: v for k, v in have.items() if k != "mode"})
    assert {"mode": "curricular", **cfg.settings()} == have
    s = CTOConfig(perturbations=8, starts="h", start_base="policy").settings()
    assert s["starts"] == "h" and s["start_base"] == "policy"
