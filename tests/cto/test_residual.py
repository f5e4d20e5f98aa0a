"""The closed-loop residual gate (bench/cto/residual.py): CMA-ES on a residual added to a policy's actions."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bench.cto import residual as rs

ROOT = Path(__file__).resolve().parents[2]
PPO = ROOT / "results/cto-rl-v2/campaign/LaikagoJumpUp-v1/ppo/seed0"
TINY = ["--generations", "2", "--popsize", "4", "--k", "2", "--select-every", "1"]


@pytest.fixture(scope="module")
def policy():
    from bench.evaluate import load_run

    return load_run(PPO)


def test_plan_interpolates_to_zero():
    plan = rs.ResidualPlan(keyframes=3, knot_steps=4)
    x = np.arange(plan.dim, dtype=float).reshape(3, 12) + 1.0
    a = plan.actions(x.ravel(), 20)
    assert a.shape == (20, 12) and plan.window == 12
    assert np.array_equal(a[[0, 4, 8]], x)  # the keyframes themselves
    assert np.allclose(a[2], (x[0] + x[1]) / 2) and np.allclose(a[10], x[2] / 2)  # linear, down to the zero knot
    assert not a[12:].any()  # exact zeros after the window
    with pytest.raises(ValueError, match="expected 36 residual parameters"):
        plan.actions(np.zeros(35), 20)
    sag = rs.ResidualPlan(keyframes=3, knot_steps=4, channels="sagittal")
    y = np.arange(sag.dim, dtype=float) + 1.0
    s = sag.actions(y, 20)
    assert sag.dim == 12 and not s[:, [0, 3, 6, 9]].any()  # no abduction
    assert np.array_equal(s[:, 1:3], s[:, 4:6]) and np.array_equal(s[:, 7:9], s[:, 10:12])  # left = right
    assert np.array_equal(s[4, [1, 2, 7, 8]], y[4:8]) and not s[12:].any()


def test_zero_residual_reproduces_the_policy_rollout(policy):
    """Policy + a residual of zeros, restored from a harvested state, takes the policy's own
    harvested actions bit for bit (harvest frame: no translation) and ends the same way."""
    from bench.cto.harvest import ARRAYS, Harvest, harvest_one

    env = rs.make_env(policy)
    r = harvest_one(policy, env, 0.05, 3, 1.0, 3.0, 40, cto_x=3.0)
    h = Harvest({"heights": [0.05]}, {n: np.asarray(r[n])[None, None] for n in ARRAYS})
    actor, plan = rs.PolicyActor(policy), rs.ResidualPlan()
    zero = rs.rollout(actor, env, h, 0, 0, 3.0, plan.actions(np.zeros(plan.dim), 40), 40)
    alone = rs.rollout(actor, env, h, 0, 0, 3.0, None, 40)
    L = r["policy_length"]
    assert zero["length"] == L and np.array_equal(zero["actions"], r["policy_actions"][:L])
    assert zero["success"] == r["policy_success"] and zero["terminated"] == r["policy_terminated"]
    assert zero["return"] == alone["return"] and np.array_equal(zero["actions"], alone["actions"])
    # a nonzero residual changes the actions by itself (clipped) at the first step
    res = plan.actions(np.full(plan.dim, 0.3), 40)
    pushed = rs.rollout(actor, env, h, 0, 0, 3.0, res, 1)
    assert np.array_equal(pushed["actions"][0], np.clip(r["policy_actions"][0] + 0.3, -1, 1))
    env.close()


@pytest.fixture(scope="module")
def harvested(tmp_path_factory):
    from bench.cto.harvest import main as harvest_main

    out = tmp_path_factory.mktemp("harvest") / "h"
    assert harvest_main(["--run", str(PPO), "--heights", "0.05", "--opt", "3", "--select", "2", "--val", "2",
                         "--horizon", "45", "--out", str(out)]) == 0
    return out


@pytest.mark.slow  # a harvest and 2 generations of closed-loop rollouts (~10 s)
def test_gate_files_hold_the_measured_numbers(policy, harvested, tmp_path):
    from bench.cto.harvest import load

    out = tmp_path / "gate"
    assert rs.main(["--run", str(PPO), "--harvest", str(harvested), "--height", "0.05", *TINY, "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    h = load(harvested)
    env, actor = rs.make_env(policy), rs.PolicyActor(policy)
    plan = rs.ResidualPlan(s["settings"]["keyframes"], s["settings"]["knot_steps"])
    val, T = h.indices("val"), s["settings"]["horizon"]
    assert T == 45 and s["val_trials"] == 2 and s["evaluations"] == 8
    f_pol, s_pol, _ = rs.evaluate(actor, env, h, 0, val, 0.0, None, T)
    f_res, s_res, _ = rs.evaluate(actor, env, h, 0, val, 0.0, plan.actions(np.array(s["stored"]["params"]), T), T)
    env.close()
    assert s["policy_val_successes"] == int(s_pol.sum()) and s["residual_val_successes"] == int(s_res.sum())
    assert s["residual_val_objective"] == float(f_res.mean())
    assert s["policy_val_successes"] == s["harvest_policy_val_successes"] == int(h.arrays["policy_success"][0, val].sum())
    assert s["gate_pass"] == (s_res.mean() >= 0.8 and s_pol.mean() <= 0.3)
    assert [c["generation"] for c in s["select_history"]] == [0, 1, 2]
    hist = pd.read_csv(out / "history.csv")
    assert list(hist.generation) == [0, 1] and hist.env_steps.is_monotonic_increasing
    assert s["env_steps"] > hist.env_steps.iloc[-1] and s["steps_per_cpu_s"] > 0
    row = (out / "table.md").read_text().splitlines()[4]
    assert row.startswith(f"| 0.05 | {s['policy_val_successes']}/2 | {s['residual_val_successes']}/2 |")
    assert "2 x 4 x 2" in row


@pytest.mark.parametrize("args, msg", [
    (["--height", "0.3"], "has no starts at height 0.3 m"),
    (["--height", "0.05", "--k", "4"], "--k in [1, 3]"),
])
def test_errors(harvested, tmp_path, capsys, args, msg):
    out = tmp_path / "gate"
    assert rs.main(["--run", str(PPO), "--harvest", str(harvested), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and msg in err[0] and not out.exists()


def test_harvest_of_another_model(harvested, tmp_path, capsys):
    other = ROOT / "results/cto-rl-v2/pilot-ppo-aids/LaikagoJumpUp-v1/ppo/seed0"
    assert rs.main(["--run", str(other), "--harvest", str(harvested), "--height", "0.05", "--out",
                    str(tmp_path / "g")]) == 2
    assert "harvested from another model" in capsys.readouterr().err


def test_opt_starts_per_generation_or_fixed():
    pool = np.arange(1, 65)
    fresh, fixed = rs.GateConfig(0.3, k=8), rs.GateConfig(0.3, k=8, fixed_starts=True)
    a, b = rs.opt_starts(pool, fresh, 0), rs.opt_starts(pool, fresh, 1)
    assert len(set(a)) == 8 and set(a) <= set(pool) and not np.array_equal(a, b)
    assert np.array_equal(rs.opt_starts(pool, fixed, 0), a) and np.array_equal(rs.opt_starts(pool, fixed, 7), a)
