"""Interval estimates equal rliable's on the same arrays with the same seed; tables equal hand counts."""

import numpy as np
import pandas as pd
import pytest
import scipy.stats
from rliable import library as rly
from rliable import metrics as rm

from bench.report import stats as S
from bench.report.data import load_runs
from bench.report.references import load_references
from bench.report.synthetic import write_run

REPS = 300


def _scores(seed=0):
    rng = np.random.default_rng(seed)
    return {"PPO": rng.normal(0.6, 0.2, (5, 3)), "SAC": rng.normal(0.9, 0.2, (5, 3)),
            "A2C": rng.normal(0.3, 0.2, (4, 3))}


def _rliable(scores, func, reps, seed):
    np.random.seed(seed)
    return rly.get_interval_estimates({"k": scores}, func, reps=reps)


@pytest.mark.parametrize("metric,func", [("iqm", rm.aggregate_iqm), ("median", rm.aggregate_median),
                                         ("mean", rm.aggregate_mean),
                                         ("optimality_gap", rm.aggregate_optimality_gap)])
def test_aggregate_intervals_equal_rliable(metric, func):
    sd = _scores()
    agg = S.aggregate_metrics(sd, reps=REPS, seed=7)
    for algo, s in sd.items():
        point, ci = _rliable(s, lambda x: np.array([func(x)]), REPS, 7)
        row = agg[(agg.algo == algo) & (agg.metric == metric)].iloc[0]
        assert row.estimate == pytest.approx(point["k"][0], abs=1e-12)
        assert row.lower == pytest.approx(ci["k"][0, 0], abs=1e-12)
        assert row.upper == pytest.approx(ci["k"][1, 0], abs=1e-12)
        assert row.lower < row.estimate < row.upper or metric == "median"
        assert (row.n_runs, row.n_tasks, row.reps) == (s.shape[0], 3, REPS)


def test_seeding_is_fixed_and_restores_the_global_rng():
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    a = S.aggregate_metrics(_scores(), reps=100, seed=1)
    assert np.array_equal(np.random.get_state()[1], before)
    b = S.aggregate_metrics({"PPO": _scores()["PPO"]}, reps=100, seed=1)
    # the same per algorithm whatever else is in the report
    pd.testing.assert_frame_equal(a[a.algo == "PPO"].reset_index(drop=True), b)
    c = S.aggregate_metrics(_scores(), reps=100, seed=2)
    assert not np.allclose(a["lower"], c["lower"])


def test_probability_of_improvement_equals_rliable():
    sd = _scores(1)
    poi = S.probability_of_improvement(sd, reps=REPS, seed=3)
    assert list(zip(poi.algo_x, poi.algo_y)) == [("PPO", "SAC"), ("PPO", "A2C"), ("SAC", "A2C")]
    for r in poi.itertuples():
        point, ci = _rliable([sd[r.algo_x], sd[r.algo_y]], rm.probability_of_improvement, REPS, 3)
        assert r.estimate == pytest.approx(point["k"], abs=1e-12)
        assert (r.lower, r.upper) == pytest.approx(tuple(np.ravel(ci["k"])), abs=1e-12)


def test_performance_profiles_equal_rliable():
    sd = _scores(2)
    taus = np.linspace(0, 1.5, 16)
    prof = S.performance_profiles(sd, taus=taus, reps=REPS, seed=4)
    for algo, s in sd.items():
        np.random.seed(4)
        p, ci = rly.create_performance_profile({algo: s}, taus, reps=REPS)
        g = prof[prof.algo == algo]
        np.testing.assert_allclose(g["fraction"], p[algo], atol=1e-12)
        np.testing.assert_allclose(g["lower"], ci[algo][0], atol=1e-12)
        np.testing.assert_allclose(g["upper"], ci[algo][1], atol=1e-12)


def test_learning_curve_points_equal_the_csv(suite):
    rs = load_runs(suite)
    aligned, notes = S.align_curves(rs.curves)
    assert notes == []
    curves = S.curve_intervals(aligned, reps=REPS, seed=0)
    g = curves[(curves.env == "Hopper-v5") & (curves.algo == "SAC")].sort_values("timesteps")
    # by hand from the files: per seed, mean over each evaluation's episodes; then IQM over seeds
    wide = np.stack([pd.read_csv(suite / "Hopper-v5" / "SAC" / f"seed{s}" / "eval.csv")
                     .groupby("timesteps")["return"].mean().to_numpy() for s in range(5)])
    steps = pd.read_csv(suite / "Hopper-v5" / "SAC" / "seed0" / "eval.csv")["timesteps"].unique()
    np.testing.assert_array_equal(g["timesteps"], steps)
    np.testing.assert_allclose(g["estimate"], scipy.stats.trim_mean(wide, 0.25, axis=0), atol=1e-9)
    assert (g["n_seeds"] == 5).all()
    # the band is rliable's interval estimate on (seeds x 1 x steps), IQM at each step
    point, ci = _rliable(wide[:, None, :], lambda s: np.array(
        [rm.aggregate_iqm(s[:, :, t]) for t in range(s.shape[-1])]), REPS, 0)
    np.testing.assert_allclose(g["lower"], ci["k"][0], atol=1e-9)
    np.testing.assert_allclose(g["upper"], ci["k"][1], atol=1e-9)
    mean = S.curve_intervals(aligned, stat="mean", reps=10)
    m = mean[(mean.env == "Hopper-v5") & (mean.algo == "SAC")].sort_values("timesteps")
    np.testing.assert_allclose(m["estimate"], wide.mean(axis=0), atol=1e-9)


def test_curves_with_different_evaluation_steps_are_interpolated(tmp_path):
    # seed 0 evaluates at 0, 10, 20, 30; seed 1 at 5, 15, 25 (returns = steps, so interpolation is exact)
    write_run(tmp_path, "Hopper-v5", "PPO", 0, [0, 10, 20, 30], np.array([0.0, 10, 20, 30]))
    write_run(tmp_path, "Hopper-v5", "PPO", 1, [5, 15, 25], np.array([5.0, 15, 25]) + 100)
    write_run(tmp_path, "Hopper-v5", "SAC", 0, [1, 2], np.array([[1.0, 3.0], [5.0, 7.0]]))  # one seed
    aligned, notes = S.align_curves(load_runs(tmp_path).curves)
    ppo = aligned[aligned.algo == "PPO"]
    assert sorted(ppo.timesteps.unique()) == [5, 10, 15, 20, 25]  # inside the common span [5, 25]
    s0 = ppo[ppo.seed == 0].sort_values("timesteps")["return"].to_numpy()
    s1 = ppo[ppo.seed == 1].sort_values("timesteps")["return"].to_numpy()
    np.testing.assert_allclose(s0, [5, 10, 15, 20, 25])
    np.testing.assert_allclose(s1, [105, 110, 115, 120, 125])
    assert any("stops at 25 steps" in n for n in notes)
    curves = S.curve_intervals(aligned, stat="mean", reps=50)
    sac = curves[curves.algo == "SAC"].sort_values("timesteps")
    np.testing.assert_allclose(sac["estimate"], [2.0, 6.0])  # episode means, one seed, no band
    assert sac["lower"].isna().all()


def test_run_scores_last_evaluation_or_test_episodes(suite, episodes_csv):
    rs = load_runs(suite)
    sc = S.run_scores(rs.curves)
    raw = pd.read_csv(suite / "Walker2d-v5" / "PPO" / "seed2" / "eval.csv")
    want = raw[raw.timesteps == raw.timesteps.max()]["return"].mean()
    row = sc.query("env == 'Walker2d-v5' and algo == 'PPO' and seed == 2").iloc[0]
    assert row.score == pytest.approx(want) and row.n_episodes == 3 and row.source == "last evaluation (8000 steps)"
    _, eps = episodes_csv
    eps = eps.assign(env="Walker2d-v5", algo=eps["algo"].replace({"CTO-RL": "PPO"}))
    sc2 = S.run_scores(rs.curves, eps)
    row2 = sc2.query("env == 'Walker2d-v5' and algo == 'PPO' and seed == 2").iloc[0]
    assert row2.source == "test episodes"
    assert row2.score == pytest.approx(eps[(eps.algo == "PPO") & (eps.seed == 2)]["return"].mean())
    assert len(sc2) == len(sc)


def test_normalisation_and_score_matrices(suite):
    refs = load_references()
    sc = S.normalise_scores(S.run_scores(load_runs(suite).curves), refs)
    r = sc.iloc[0]
    ref = refs[r.env]
    assert r.normalised == pytest.approx((r.score - ref["random"]) / (ref["reference"] - ref["random"]))
    # drop one SAC run on Hopper, add an env without a reference, and an env only PPO has
    sc = sc.drop(sc.query("env == 'Hopper-v5' and algo == 'SAC' and seed == 4").index)
    extra = pd.DataFrame(dict(env=["LaikagoJumpUp-v0", "HalfCheetah-v5"], algo=["PPO", "PPO"], seed=[0, 0],
                              score=[1.0, 1.0], n_episodes=[1, 1], source=["x", "x"]))
    sc = pd.concat([sc, S.normalise_scores(extra, refs)], ignore_index=True)
    mats, tasks, notes = S.score_matrices(sc)
    assert tasks == ["BipedalWalker-v3", "Hopper-v5", "Walker2d-v5"]
    assert mats["SAC"].shape == (4, 3) and mats["PPO"].shape == (5, 3)
    assert any("LaikagoJumpUp-v0" in n for n in notes)
    assert any("PPO: left out of aggregates on HalfCheetah-v5" in n for n in notes)
    assert any("SAC: 4 runs per environment" in n for n in notes)
    w = sc.query("env == 'Walker2d-v5' and algo == 'SAC'").sort_values("seed")["normalised"].to_numpy()
    np.testing.assert_allclose(mats["SAC"][:, 2], w[:4])


def test_success_rate_equals_counts(episodes_csv):
    _, eps = episodes_csv
    s = S.success_by_parameter(eps, "height")
    assert len(s) == 2 * 2 * 9  # envs x algos x heights
    for r in s.sample(8, random_state=0).itertuples():
        sel = eps[(eps.env == r.env) & (eps.algo == r.algo) & np.isclose(eps.height, r.value)]
        assert r.episodes == len(sel) == 3 * 4
        assert r.successes == sel.is_success.sum()
        assert r.rate == pytest.approx(sel.is_success.mean())
        assert r.lower <= r.rate <= r.upper
    overall = S.success_overall(eps)
    r = overall.query("env == 'LaikagoHurdle-v0' and algo == 'PPO'").iloc[0]
    sel = eps[(eps.env == "LaikagoHurdle-v0") & (eps.algo == "PPO")]
    assert (r.successes, r.episodes, r.n_seeds) == (sel.is_success.sum(), len(sel), 3)


def test_continuous_parameter_is_binned():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 10, 400)
    eps = pd.DataFrame(dict(env="E", algo="A", seed=rng.integers(0, 3, 400), episode=range(400),
                            **{"return": 0.0}, length=1, is_success=(x < 5).astype(float), x=x))
    s = S.success_by_parameter(eps, "x")
    assert len(s) == 10 and s["episodes"].sum() == 400
    assert (s["bin_upper"] - s["bin_lower"]).round(9).nunique() == 1
    assert s.iloc[0].rate == 1.0 and s.iloc[-1].rate == 0.0


def test_pair_verdict_reads_either_order_and_judges_by_the_interval():
    import pandas as pd

    from bench.report.stats import pair_verdict

    poi = pd.DataFrame({"env": ["A", "A", "B"], "algo_x": ["trpo", "ppo", "ppo"], "algo_y": ["ppo", "vpg", "vpg"],
                        "estimate": [0.9, 0.6, 1.0], "lower": [0.7, 0.3, 1.0], "upper": [1.0, 0.9, 1.0]})
    assert pair_verdict(poi, "trpo", "ppo", env="A") == ("holds", 0.9, 0.7, 1.0)
    word, p, lo, hi = pair_verdict(poi, "ppo", "trpo", env="A")  # the reverse pair: 1 - P, bounds swapped
    assert word == "reversed" and (p, lo, hi) == pytest.approx((0.1, 0.0, 0.3))
    assert pair_verdict(poi, "ppo", "vpg", env="A")[0] == "not separated"
    assert pair_verdict(poi, "ppo", "vpg", env="B")[0] == "holds"
    assert pair_verdict(poi, "trpo", "vpg", env="A") is None
    assert pair_verdict(poi[poi.env == "B"].drop(columns="env"), "vpg", "ppo")[0] == "reversed"  # no env column
