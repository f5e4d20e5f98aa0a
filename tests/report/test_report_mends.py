"""Issue 10 mends: honest statistics at small n, forward distance, figures, default episodes lookup."""

import numpy as np
import pandas as pd
import pytest

from bench.report import plots as P
from bench.report import stats as S
from bench.report.build import compute_report
from bench.report.render import write_report
from bench.report.synthetic import make_suite


@pytest.fixture
def two_seeds(tmp_path):
    """2 algos x 2 seeds on Hopper: the grid's small-n situation."""
    root = tmp_path / "results"
    make_suite(root, {"Hopper-v5": (16.67, 3606.0)}, {"PPO": 0.6, "SAC": 0.2}, range(2), n_evals=4,
               eval_freq=1000, episodes_per_eval=2, noise=0.01)
    return root


def test_intervals_from_fewer_than_5_runs_carry_the_warning_and_the_points(tmp_path, two_seeds):
    rep = compute_report(two_seeds, episodes=False, reps=50, fast_reps=50)
    assert rep.settings["min_runs"] == 2
    poi = rep.tables["probability_of_improvement"]
    assert poi.loc[0, "estimate"] == 1.0 and poi.loc[0, "lower"] == 1.0  # P = 1.000 [1.000, 1.000] from 2 seeds
    write_report(rep, tmp_path / "out")
    md = (tmp_path / "out" / "report.md").read_text()
    assert "Warning: fewer than 5 runs per algorithm (as few as 2)" in md
    agg_rows = [l for l in md.splitlines() if l.startswith("| PPO | 2 x 1 |") or l.startswith("| SAC | 2 x 1 |")]
    poi_rows = [l for l in md.splitlines() if l.startswith("| PPO | SAC |")]
    assert len(agg_rows) == 2 and len(poi_rows) == 1
    assert all("only 2 runs (< 5): not a reliable interval" in l for l in agg_rows + poi_rows)
    per_run = pd.read_csv(tmp_path / "out" / "tables" / "per_run_scores.csv")
    assert len(per_run) == 4 and set(per_run["seed"]) == {0, 1}
    # the figure draws each run's value and marks the small n
    ax = rep.figures["aggregate_metrics"].axes[1]  # IQM
    dots = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert sum(len(ln.get_xdata()) for ln in dots) == 4
    assert any("n=2 < 5" in t.get_text() for t in ax.texts)
    poi_ax = rep.figures["probability_of_improvement"].axes[0]
    assert any("n=2 < 5" in t.get_text() for t in poi_ax.texts)


def test_no_warning_from_5_runs(tmp_path):
    root = tmp_path / "r"
    make_suite(root, {"Hopper-v5": (16.67, 3606.0)}, {"PPO": 0.6, "SAC": 0.2}, range(5), n_evals=3,
               eval_freq=1000, episodes_per_eval=1, noise=0.05)
    rep = compute_report(root, episodes=False, reps=30, fast_reps=30)
    write_report(rep, tmp_path / "out")
    md = (tmp_path / "out" / "report.md").read_text()
    assert "not a reliable interval" not in md and "per_run_scores" not in rep.tables


def _renderer(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _overlaps(labels) -> bool:
    boxes = sorted((b.x0, b.x1) for b in labels)
    return any(a[1] > b[0] for a, b in zip(boxes, boxes[1:]))


def test_aggregate_panel_ticks_never_overlap_at_a_tiny_interval():
    rows = []
    for algo, est in (("PPO", 0.273), ("SAC", 0.2731)):
        for metric in ("median", "iqm", "mean", "optimality_gap"):
            rows.append(dict(algo=algo, metric=metric, estimate=est, lower=est - 3e-4, upper=est + 3e-4,
                             n_runs=2, n_tasks=1))
    fig = P.plot_aggregate_metrics(pd.DataFrame(rows))
    renderer = _renderer(fig)
    for ax in fig.axes:
        lo, hi = ax.get_xlim()
        labels = [t.get_window_extent(renderer) for t, loc in zip(ax.get_xticklabels(), ax.get_xticks())
                  if t.get_text() and lo <= loc <= hi]
        assert 2 <= len(labels) <= 5 and not _overlaps(labels), [t.get_text() for t in ax.get_xticklabels()]
        lo, hi = ax.get_xlim()
        assert hi - lo >= 0.1 - 1e-9
    assert fig.get_size_inches()[0] * fig.dpi >= 800


def test_performance_profile_taus_fit_the_data():
    sd = {"A": np.array([[0.05], [0.1], [0.2]]), "B": np.array([[0.15], [0.25], [0.28]])}
    prof = S.performance_profiles(sd, reps=20)
    assert prof["tau"].max() < 0.3 and prof["tau"].min() < 0.05
    first = prof[prof["tau"] == prof["tau"].min()]
    last = prof[prof["tau"] == prof["tau"].max()]
    assert (first["fraction"] == 1).all() and (last["fraction"] == 0).all()
    fig = P.plot_performance_profiles(prof)
    assert fig.axes[0].get_xlim()[1] < 0.3


def test_learning_curves_are_large_with_the_legend_outside_the_panels(two_seeds):
    rep = compute_report(two_seeds, episodes=False, reps=20, fast_reps=20)
    fig = rep.figures["learning_curves"]
    w, h = fig.get_size_inches() * fig.dpi
    assert w >= 800 and h >= 400
    assert len(fig.legends) == 1
    renderer = _renderer(fig)
    leg = fig.legends[0].get_window_extent(renderer)
    assert all(leg.x0 >= ax.get_window_extent(renderer).x1 for ax in fig.axes if ax.get_visible())


def _evaluate_like_episodes(path):
    """What `bench evaluate --sweep height=0:0.4:0.05` writes for cto-rl and ppo on one Laikago task."""
    rng = np.random.default_rng(3)
    rows = []
    heights = [round(0.05 * k, 10) for k in range(9)]
    for algo, p0 in (("cto-rl", 0.95), ("ppo", 0.6)):
        for seed in range(2):
            for h in heights:
                for ep in range(5):
                    ok = rng.random() < p0 - 1.2 * h * (algo == "ppo")
                    rows.append(dict(env="LaikagoJumpUp-v0", algo=algo, seed=seed, run_dir=f"r/{algo}/seed{seed}",
                                     episode=ep, **{"return": 100.0 * ok}, length=200, distance=1.5 + ok,
                                     is_success=bool(ok), height=h, x=2.0 + 0.1 * ep))
    df = pd.DataFrame(rows)
    df.to_csv(path, index=False)
    return df


def test_success_by_height_two_algos_wilson_from_an_evaluate_sweep(tmp_path, two_seeds):
    import statsmodels.stats.proportion as sm

    df = _evaluate_like_episodes(tmp_path / "episodes.csv")
    rep = compute_report(two_seeds, episodes=tmp_path / "episodes.csv", reps=20, fast_reps=20)
    sp = rep.tables["success_by_parameter"]
    by_h = sp[sp["param"] == "height"]
    assert set(by_h["algo"]) == {"cto-rl", "ppo"} and len(by_h) == 2 * 9
    for r in by_h.itertuples():
        sel = df[(df.algo == r.algo) & np.isclose(df.height, r.value)]
        k, n = int(sel.is_success.sum()), len(sel)
        lo, hi = sm.proportion_confint(k, n, alpha=0.05, method="wilson")
        assert (r.successes, r.episodes) == (k, n)
        assert r.lower == pytest.approx(lo, abs=1e-12) and r.upper == pytest.approx(hi, abs=1e-12)
    assert "distance" not in set(sp["param"])  # forward distance is an outcome, not a task parameter
    assert "success_by_height" in rep.figures
    es = rep.tables["episode_summary"].set_index("algo")
    assert es.loc["ppo", "mean_distance"] == pytest.approx(df[df.algo == "ppo"].distance.mean())
    assert es.loc["cto-rl", "mean_length"] == 200
    assert "seed_std (ddof=1)" in es.columns


def test_default_episodes_from_bench_evaluates_default_output(tmp_path, two_seeds, monkeypatch, capsys):
    from bench.report import data as D

    home = tmp_path / "home"
    monkeypatch.setenv("BENCH_HOME", str(home))
    (home / "reports").mkdir(parents=True)
    eps = home / "reports" / "episodes.csv"
    pd.DataFrame({"env": ["Hopper-v5"], "algo": ["PPO"], "seed": [0], "run_dir": ["/elsewhere/seed0"],
                  "episode": [0], "return": [1.0], "length": [5]}).to_csv(eps, index=False)
    assert D.default_episodes_path(two_seeds) is None  # it holds other runs' episodes: not used
    pd.DataFrame({"env": ["Hopper-v5"], "algo": ["PPO"], "seed": [0],
                  "run_dir": [str(two_seeds / "Hopper-v5/PPO/seed0")], "episode": [0], "return": [1.0],
                  "length": [5]}).to_csv(eps, index=False)
    assert D.default_episodes_path(two_seeds) == eps
    from bench.cli import main

    assert main(["report", "--runs", str(two_seeds), "--reps", "20", "--fast-reps", "20", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"scores: test episodes from {eps} (1 runs); 3 runs absent from it scored by their last")
    assert (home / "reports" / "report.md").is_file()  # default --out under output_root()
