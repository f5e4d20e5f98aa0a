"""CTO v2 (issue 28 step 2): perturbed starts, robust objective, schema-2 buffer, perturbation table."""

import json
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.cto.buffer import load_buffer
from bench.cto.optimize import CTOConfig, run_stage
from bench.cto.robust import Perturbations, RobustEvaluator, replay_perturbed, robustness_table, stage_perturbations
from bench.cto.trajectory import Parametrisation, knots_to_actions
from bench.errors import UserError

ROOT = Path(__file__).resolve().parents[2]
ROBUST = ["--task", "jump_up", "--stages", "2", "--max-height", "0.05", "--horizon-steps", "20", "--iterations", "2",
          "--popsize", "4", "--workers", "1", "--gait", "phase", "--perturbations", "2", "--select-trials", "3", "--val-trials", "4",
          "--no-vanilla"]


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ctov2") / "run"
    assert main(["cto", *ROBUST, "--out", str(out)]) == 0
    return out


def _step_objective(rep_rewards_sum, success, terminated):
    return -(rep_rewards_sum + 100.0 * success - 30.0 * terminated)


def test_perturbations_seeded_and_bounded():
    a, b = Perturbations.draw(200, [0, 3, 1]), Perturbations.draw(200, [0, 3, 1])
    assert np.array_equal(a.joints, b.joints) and np.array_equal(a.dv, b.dv) and len(a) == 200
    assert np.abs(a.joints).max() <= 0.02 and np.abs(a.dv).max() <= 0.3
    assert np.abs(a.joints).max() > 0.019 and np.abs(a.dv).max() > 0.29  # the whole box is used
    c = Perturbations.draw(200, [0, 3, 2])
    assert not np.array_equal(a.dv, c.dv)


def test_robust_objective_is_the_mean_over_exactly_the_k_starts():
    """f = mean over the K perturbed starts of the per-start objective, each start's rollout equal to an
    env.step replay from that start (bit for bit); seeded, so a second evaluator gives the same f."""
    import gymnasium as gym

    import envs  # noqa: F401

    par = Parametrisation(30, 5, "phase")
    xs = 0.3 * np.random.default_rng(1).standard_normal((3, par.dim))
    pert = Perturbations.draw(3, [7, 0, 1])
    ev = RobustEvaluator("jump_up", 0.0, 0.0, par, 1, pert, target=1.0)
    ev2 = RobustEvaluator("jump_up", 0.0, 0.0, par, 1, Perturbations.draw(3, [7, 0, 1]), target=1.0)
    ev3 = RobustEvaluator("jump_up", 0.0, 0.0, par, 1, Perturbations.draw(3, [8, 0, 1]), target=1.0)
    try:
        f, res = ev(xs)
        f2, _ = ev2(xs)
        f3, _ = ev3(xs)
    finally:
        for e in (ev, ev2, ev3):
            e.close()
    assert np.array_equal(f, f2) and not np.array_equal(f, f3)
    assert res.per_start.shape == (3, 3) and np.allclose(f, res.per_start.mean(0))
    env = gym.make("LaikagoJumpUp-v0", reset_noise_scale=0.0)
    acts = knots_to_actions(xs, par)
    expect = np.zeros((3, 3))
    for k in range(3):
        for b in range(3):
            rep = replay_perturbed(env, acts[b], pert.joints[k], pert.dv[k], {"height": 0.0, "x": 0.0})
            base = env.unwrapped
            # rewards re-summed in step order from a second replay through the env's reward
            env.reset(seed=0, options={"height": 0.0, "x": 0.0})
            from bench.cto.robust import perturb

            perturb(base, pert.joints[k], pert.dv[k])
            total = 0.0
            for t in range(len(rep["qpos"]) - 1):
                _, r, *_ = env.step(acts[b, t])
                total = total + r
            expect[k, b] = _step_objective(total, rep["is_success"], rep["terminated"])
    env.close()
    assert np.allclose(res.per_start, expect, rtol=0, atol=1e-9)


def test_fresh_starts_each_generation_and_selection_on_fixed_starts():
    cfg = CTOConfig(task="jump_up", perturbations=2, select_trials=3)
    a, b = stage_perturbations(cfg, 1, "opt", 0), stage_perturbations(cfg, 1, "opt", 1)
    assert len(a) == 2 and not np.array_equal(a.dv, b.dv)
    assert np.array_equal(stage_perturbations(cfg, 1, "opt", 1).dv, b.dv)  # seeded per generation
    s1, v1 = stage_perturbations(cfg, 1, "select"), stage_perturbations(cfg, 1, "val", 5)
    assert len(s1) == 3 and not np.array_equal(s1.dv[:2], a.dv) and len(v1) == cfg.val_trials


def test_tiny_robust_cma_improves_the_objective():
    cfg = CTOConfig(task="jump_up", stages=1, max_height=0.05, iterations=4, popsize=6, horizon_steps=30,
                    gait="phase", perturbations=2, workers=1)
    par = cfg.par
    ev = RobustEvaluator("jump_up", 0.05, 0.0, par, 1, stage_perturbations(cfg, 0, "opt"), target=1.0)
    try:
        f0 = float(ev(np.zeros((1, par.dim)))[0][0])
        r = run_stage(ev, np.zeros(par.dim), 0.4, cfg, 0, 0, log=lambda _m: None)
    finally:
        ev.close()
    best = [h["best_so_far"] for h in r.history]
    assert r.evaluations == 25 and len(best) == 4 and best == sorted(best, reverse=True)  # + the start
    assert r.best_objective < f0 - 1.0  # better than standing still (f0) by more than noise
    assert {"gen_best_rate", "gen_max_rate"} <= set(r.history[0])


def test_schema2_buffer_round_trip(robust_run):
    buf = load_buffer(robust_run / "curricular", task="jump_up")
    man = json.loads((robust_run / "curricular" / "buffer.json").read_text())
    assert buf.schema == 2 and man["schema"] == 2 and man["parametrisation"]["gait"] == "phase"
    assert buf.arrays["perturb_joints"].shape == (2, 3, 12) and buf.arrays["perturb_dv"].shape == (2, 3)
    cfg = CTOConfig(task="jump_up", seed=0, perturbations=2, select_trials=3, val_trials=4)
    for k in range(2):
        p = stage_perturbations(cfg, k, "select")  # the stored set: the starts that picked the solution
        assert np.array_equal(buf.arrays["perturb_joints"][k], p.joints)
        assert np.array_equal(buf.arrays["perturb_dv"][k], p.dv)
        st = man["stages"][k]
        assert st["val_trials"] == 4 and st["success_rate_val"] == buf.arrays["val_rate"][k]
        assert st["success_rate_opt"] in (0.0, 1 / 3, 2 / 3, 1.0)
        L = int(buf.arrays["length"][k])
        assert np.array_equal(buf.plan(k), knots_to_actions(buf.arrays["params"][k], Parametrisation(20, 5, "phase")))
        assert buf.plan(k).shape == (20, 12) and np.array_equal(buf.plan(k)[:L], buf.arrays["actions"][k, :L])
        rep = buf.replay(k)  # the nominal trajectory still replays bit for bit
        assert rep["states_match"] and rep["is_success"] == st["is_success"]
    assert man["robustness"]["perturbations"] == 2 and man["robustness"]["select_trials"] == 3 and man["robustness"]["joint_noise_rad"] == 0.02


def test_schema2_missing_robust_array_is_refused(robust_run, tmp_path):
    from bench.cto.buffer import ARRAYS, save_buffer

    buf = load_buffer(robust_run / "curricular")
    arrays = {k: v.copy() for k, v in buf.arrays.items()}
    arrays["perturb_dv"] = arrays["perturb_dv"][:, :2]
    man = {k: v for k, v in buf.manifest.items() if k not in ("schema", "kind", "npz_sha256")}
    save_buffer(tmp_path / "buffer.npz", man, arrays)
    with pytest.raises(UserError, match=r"perturb_joints has shape \(2, 3, 12\), expected \(2, 2, 12\)"):
        load_buffer(tmp_path)
    save_buffer(tmp_path / "buffer.npz", man, {k: arrays[k] for k in ARRAYS})  # no robust arrays: schema 1
    assert load_buffer(tmp_path).schema == 1


def test_committed_schema1_buffers_still_load():
    for task in ("hurdle", "jump_up"):
        buf = load_buffer(ROOT / "results" / "cto" / task / "curricular", task=task)
        assert buf.schema == 1 and "perturb_dv" not in buf.arrays and len(buf) == 9
        assert np.array_equal(buf.plan(4), buf.trajectory(4)["actions"])  # schema 1: up to the nominal end


def test_table_counts_equal_env_step_replays():
    """A committed v0 stage on a small sample: each trial's success equals an env.step replay from the
    same perturbed start."""
    buf = load_buffer(ROOT / "results" / "cto" / "jump_up" / "curricular", task="jump_up")
    df = robustness_table(buf, trials=6, seed=3, stages=[2])
    pert = Perturbations.draw(6, [3, 2])
    env = buf.make_env()
    tr = buf.trajectory(2)
    succ = [replay_perturbed(env, tr["actions"], j, dv, buf.manifest["stages"][2]["reset_options"])["is_success"]
            for j, dv in zip(pert.joints, pert.dv)]
    env.close()
    assert list(df.stage) == [2] and df.trials.iloc[0] == 6
    assert df.successes.iloc[0] == sum(succ) and 0 < sum(succ) < 6  # a sample that discriminates


def test_robustness_bad_input(tmp_path, capsys):
    assert main(["cto", "--task", "hurdle", "--robustness", str(ROOT / "results" / "cto" / "jump_up" / "curricular"),
                 "--trials", "2", "--report-dir", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "is for task 'jump_up', not 'hurdle'" in err and "\n" not in err
    assert main(["cto", "--task", "hurdle", "--robustness", str(tmp_path), "--trials", "0",
                 "--report-dir", str(tmp_path / "r")]) == 2
    assert "--trials must be >= 1, got 0" in capsys.readouterr().err
    assert main(["cto", "--task", "hurdle", "--perturbations", "2", "--target", "1.5", "--out", str(tmp_path / "o")]) == 2
    assert "--target must be in (0, 1]" in capsys.readouterr().err
    assert not (tmp_path / "r").exists() and not (tmp_path / "o").exists()


TABLES = sorted((ROOT / "reports" / "cto-v2").rglob("*_robustness.json"))


@pytest.mark.parametrize("meta_path", TABLES, ids=[p.relative_to(ROOT).as_posix() for p in TABLES])
def test_committed_perturbation_table_reproduces(meta_path):
    """One stage of each committed perturbation table, recomputed with its trials and seed: the same count
    (the first stage with a rate strictly between 0 and 1, where a wrong draw or start would show)."""
    import pandas as pd

    meta = json.loads(meta_path.read_text())
    df = pd.read_csv(meta_path.with_suffix(".csv"))
    assert len(df) == meta["stages"] == 9 and (df.trials == meta["trials"]).all()
    mixed = df[(df.successes > 0) & (df.successes < df.trials)]
    k = int(mixed.stage.iloc[0]) if len(mixed) else 0
    buf = load_buffer(ROOT / meta["buffer"], task=meta["task"])
    got = robustness_table(buf, trials=meta["trials"], seed=meta["seed"], joint_noise=meta["joint_noise_rad"],
                           speed_noise=meta["speed_noise_m_s"], stages=[k])
    assert got.successes.iloc[0] == df.successes.iloc[k], (meta_path.name, k)
    assert int(df.meets_target.sum()) == meta["stages_at_target"]


def test_init_from_a_buffer(robust_run):
    """--init: stage k starts at the init buffer's stage-k keyframes, cut or padded to the horizon,
    with its phase (0 from the symmetric v0 buffer); a buffer without the heights is refused."""
    from bench.cto.optimize import initial_means

    v0 = load_buffer(ROOT / "results" / "cto" / "jump_up" / "curricular")
    cfg = CTOConfig(task="jump_up", horizon_steps=90, gait="phase", init=str(ROOT / "results/cto/jump_up/curricular"))
    ms = initial_means(cfg)
    assert len(ms) == 9 and ms[3].shape == (77,) and ms[3][-1] == 0.0
    assert np.array_equal(ms[3][:-1], v0.arrays["params"][3][:76])
    long = CTOConfig(task="jump_up", horizon_steps=130, init=cfg.init)  # 27 knots: the last one repeated twice
    m = initial_means(long)[0].reshape(-1, 4)
    assert m.shape == (27, 4) and np.array_equal(m[25], m[24]) and np.array_equal(m[26], m[24])
    v2 = load_buffer(robust_run / "curricular")
    c2 = CTOConfig(task="jump_up", stages=2, max_height=0.05, horizon_steps=20, gait="phase",
                   init=str(robust_run / "curricular"))
    assert [float(m[-1]) for m in initial_means(c2)] == [float(p[-1]) for p in v2.arrays["params"]]
    with pytest.raises(UserError, match="has no stage at height 0.0125 m"):
        initial_means(CTOConfig(task="jump_up", stages=5, max_height=0.05, init=cfg.init))
