"""`bench report` end to end on synthetic run folders: numbers recomputed from the raw files."""

import base64
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml
from rliable import library as rly
from rliable import metrics as rm

from bench.cli import main

from .conftest import ALGOS, ENVS, SEEDS, make_test_episodes, make_test_suite
from .helpers import break_runs

REPS = 200


def _run(*argv):
    return main(["report", *map(str, argv)])


@pytest.fixture(scope="module")
def built_eps(tmp_path_factory):
    """One report (built once for the module) over a suite with broken runs and a Laikago height
    sweep found by default at results/../reports/episodes.csv."""
    tmp = tmp_path_factory.mktemp("built")
    suite = make_test_suite(tmp / "results")
    eps = make_test_episodes(tmp / "reports" / "episodes.csv")
    expected = break_runs(suite)
    out = tmp / "out"
    assert _run("--runs", suite, "--out", out, "--reps", REPS, "--seed", 5) == 0
    return (suite, out, expected), eps


@pytest.fixture
def built(built_eps):
    return built_eps[0]


def test_report_files(built):
    _, out, _ = built
    for name in ("learning_curves", "aggregate_metrics", "performance_profiles", "probability_of_improvement",
                 "success_by_height"):
        assert (out / "figures" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (out / "figures" / f"{name}.svg").read_bytes()[:500]
    for name in ("aggregate_metrics", "probability_of_improvement", "success_overall", "problems"):
        assert (out / "tables" / f"{name}.csv").stat().st_size > 0
        assert (out / "tables" / f"{name}.md").read_text().startswith("| ")
    md = (out / "report.md").read_text()
    assert md.count("![") == 5 and "figures/learning_curves.png" in md
    page = (out / "report.html").read_text()
    imgs = re.findall(r"<img [^>]*src='([^']+)'", page)
    assert len(imgs) == 5 and all(s.startswith("data:image/png;base64,") for s in imgs)
    assert base64.b64decode(imgs[0].split(",", 1)[1])[:4] == b"\x89PNG"
    assert not list(out.rglob("*.tmp"))


def test_report_lists_every_broken_run(built):
    _, out, expected = built
    probs = pd.read_csv(out / "tables" / "problems.csv")
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    for run_dir, text in expected.items():
        row = probs[probs.run_dir == run_dir]
        assert len(row) == 1 and text in row.problem.item()
        assert f"| {run_dir} |" in md and run_dir in page
    runs = pd.read_csv(out / "tables" / "runs.csv")
    assert len(runs) == len(ENVS) * len(ALGOS) * len(SEEDS) - len(expected)
    assert f"{len(runs)} runs used; left out: 5 broken, 1 incomplete, 0 missing" in md
    assert "**6 run(s) missing, broken or incomplete**" in md


def _scores_from_files(root, used):
    """Normalised last-evaluation scores straight from eval.csv and the YAML: {algo: (runs, tasks)}."""
    refs = yaml.safe_load(open(__import__("bench.report.references", fromlist=["x"]).DEFAULT_PATH))["envs"]
    tasks = sorted(ENVS)
    mats = {}
    for algo in sorted(ALGOS):
        cols = []
        for env in tasks:
            vals = []
            for seed in sorted(SEEDS):
                if (env, algo, seed) not in used:
                    continue
                ev = pd.read_csv(root / env / algo / f"seed{seed}" / "eval.csv")
                last = ev[ev.timesteps == ev.timesteps.max()]["return"].mean()
                vals.append((last - refs[env]["random"]) / (refs[env]["reference"] - refs[env]["random"]))
            cols.append(vals)
        n = min(map(len, cols))
        mats[algo] = np.array([c[:n] for c in cols]).T
    return mats


def test_throughput_table_from_the_manifests(built):
    """steps/s = steps_done / wall_time_s per run (manifests); the table's median, range and wall hours."""
    import json

    suite, out, _ = built
    runs = pd.read_csv(out / "tables" / "runs.csv")
    for r in runs.itertuples():
        m = json.loads((suite / r.run_dir / "manifest.json").read_text())
        assert r.steps_per_s == pytest.approx(round(m["steps_done"] / m["wall_time_s"], 1))
    tp = pd.read_csv(out / "tables" / "throughput.csv")
    assert len(tp) == runs.groupby(["env", "algo"]).ngroups
    for t in tp.to_dict("records"):
        sub = runs[(runs.env == t["env"]) & (runs.algo == t["algo"])]
        assert t["runs"] == len(sub)
        assert t["median steps/s"] == round(sub.steps_per_s.median())
        assert (t["min steps/s"], t["max steps/s"]) == (round(sub.steps_per_s.min()), round(sub.steps_per_s.max()))
        assert t["wall h (all runs)"] == pytest.approx(round(sub.wall_time_s.sum() / 3600, 2))
    assert (out / "tables" / "throughput.md").read_text().startswith("| env | algo | runs | median steps/s")


def test_per_environment_tables_from_the_run_scores(built):
    """Per env: mean/IQM of the run scores with intervals inside [min, max]; P(X > Y) = rliable's on raw scores."""
    from scipy.stats import trim_mean

    _, out, _ = built
    scores = pd.read_csv(out / "tables" / "scores.csv")
    m = pd.read_csv(out / "tables" / "per_task_metrics.csv")
    assert len(m) == scores.groupby(["env", "algo"]).ngroups
    for r in m.to_dict("records"):
        sub = scores[(scores.env == r["env"]) & (scores.algo == r["algo"])]["score"].to_numpy()
        assert r["n_runs"] == len(sub) and r["mean"] == pytest.approx(sub.mean())
        assert r["iqm"] == pytest.approx(trim_mean(sub, 0.25))
        assert sub.min() - 1e-9 <= r["lower"] <= r["mean"] <= r["upper"] <= sub.max() + 1e-9
        assert (r["min"], r["max"]) == pytest.approx((sub.min(), sub.max()))
    poi = pd.read_csv(out / "tables" / "per_task_improvement.csv")
    for r in poi.to_dict("records"):
        x = scores[(scores.env == r["env"]) & (scores.algo == r["algo_x"])]["score"].to_numpy()
        y = scores[(scores.env == r["env"]) & (scores.algo == r["algo_y"])]["score"].to_numpy()
        assert x.mean() >= y.mean()  # X is the one with the higher mean
        assert r["estimate"] == pytest.approx(rm.probability_of_improvement(x[:, None], y[:, None]))
    md = (out / "report.md").read_text()
    assert "## Per environment" in md and (out / "tables" / "per_task.md").read_text().startswith("| env | algo |")


def test_aggregates_equal_rliable_on_the_raw_files(built):
    root, out, _ = built
    runs = pd.read_csv(out / "tables" / "runs.csv")
    mats = _scores_from_files(root, set(zip(runs.env, runs.algo, runs.seed)))
    agg = pd.read_csv(out / "tables" / "aggregate_metrics.csv")
    assert set(agg.algo) == set(ALGOS)
    for algo, s in mats.items():
        np.random.seed(5)
        point, ci = rly.get_interval_estimates({algo: s}, lambda x: np.array([rm.aggregate_iqm(x)]), reps=REPS)
        row = agg[(agg.algo == algo) & (agg.metric == "iqm")].iloc[0]
        assert (row.n_runs, row.n_tasks) == s.shape
        assert row.estimate == pytest.approx(point[algo][0], abs=1e-9)
        assert (row.lower, row.upper) == pytest.approx((ci[algo][0, 0], ci[algo][1, 0]), abs=1e-9)
    poi = pd.read_csv(out / "tables" / "probability_of_improvement.csv")
    # algorithms in order of IQM: the better one is X
    assert list(zip(poi.algo_x, poi.algo_y)) == [("SAC", "PPO"), ("SAC", "A2C"), ("PPO", "A2C")]
    assert list(agg.algo.drop_duplicates()) == ["SAC", "PPO", "A2C"]
    r = poi[(poi.algo_x == "PPO") & (poi.algo_y == "A2C")].iloc[0]
    assert r.estimate == pytest.approx(rm.probability_of_improvement(mats["PPO"], mats["A2C"]), abs=1e-12)
    assert (r.reps, agg.reps.iloc[0]) == (REPS, REPS)  # --fast-reps 2000 is capped at --reps


def test_learning_curve_points_equal_the_csv_means(built):
    root, out, _ = built
    curves = pd.read_csv(out / "tables" / "curves.csv")
    g = curves[(curves.env == "Walker2d-v5") & (curves.algo == "PPO")].sort_values("timesteps")
    wide = np.stack([pd.read_csv(root / "Walker2d-v5" / "PPO" / f"seed{s}" / "eval.csv")
                     .groupby("timesteps")["return"].mean() for s in SEEDS])
    from scipy.stats import trim_mean

    np.testing.assert_allclose(g.estimate, trim_mean(wide, 0.25, axis=0), atol=1e-9)
    assert len(g) == 8


def test_success_rates_equal_counts_in_the_episodes_table(built_eps):
    (_, out, _), (_, eps) = built_eps
    s = pd.read_csv(out / "tables" / "success_by_parameter.csv")
    r = s[(s.env == "LaikagoJumpUp-v0") & (s.algo == "PPO") & np.isclose(s.value, 0.2)].iloc[0]
    sel = eps[(eps.env == "LaikagoJumpUp-v0") & (eps.algo == "PPO") & np.isclose(eps.height, 0.2)]
    assert (r.successes, r.episodes) == (sel.is_success.sum(), len(sel))
    assert r.rate == pytest.approx(sel.is_success.sum() / len(sel))
    md = (out / "tables" / "success_by_height.md").read_text()
    assert f"| LaikagoJumpUp-v0 | PPO | 0.200 | {int(sel.is_success.sum())} / {len(sel)} |" in md
    # test-episode scores: the Laikago envs have no reference, so they are not in the aggregates
    scores = pd.read_csv(out / "tables" / "scores.csv")
    assert (scores[scores.env.str.startswith("Laikago")].source == "test episodes").all()
    assert "LaikagoJumpUp-v0" in (out / "report.md").read_text().split("## Aggregate metrics")[1]


def test_no_episodes_flag_and_episodes_option(tmp_path, suite, episodes_csv, capsys):
    out = tmp_path / "o2"
    assert _run("--runs", suite, "--out", out, "--reps", 20, "--no-episodes", "--quiet") == 0
    assert not (out / "tables" / "success_by_parameter.csv").exists()
    assert "scores: last periodic evaluation of each run" in (out / "report.md").read_text()
    assert capsys.readouterr().out.startswith("scores: last periodic evaluation of each run")  # --quiet: no progress
    path, _ = episodes_csv
    moved = tmp_path / "elsewhere.csv"
    moved.write_text(path.read_text())
    path.unlink()
    out3 = tmp_path / "o3"
    assert _run("--runs", suite, "--out", out3, "--reps", 20, "--episodes", moved) == 0
    lines = capsys.readouterr().out.splitlines()
    # one progress line per computed stage (output is not a terminal: no live display), then the scores line
    stages = [ln for ln in lines if ln.startswith("report: ")]
    assert [ln.split()[1] for ln in stages] == ["load", "curves", "scores", "per_task", "aggregate_metrics",
                                                "performance_profiles", "probability_of_improvement", "episodes"]
    assert all(ln.endswith(" s") for ln in stages)
    assert lines[len(stages)].startswith(f"scores: test episodes from {moved} (")
    assert pd.read_csv(out3 / "tables" / "success_overall.csv").episodes.sum() == 2 * 2 * 3 * 9 * 4


@pytest.mark.parametrize("setup,msg", [
    ("nothing", "does not exist"),
    ("all_broken", "no usable run"),
    ("bad_episodes", "episodes table"),
    ("bad_reps", "--reps"),
])
def test_bad_input_is_one_line_error_exit_2(tmp_path, capsys, setup, msg):
    runs = tmp_path / "runs"
    extra = []
    if setup != "nothing":
        d = runs / "Hopper-v5" / "PPO" / "seed0"
        d.mkdir(parents=True)
        (d / "manifest.json").write_text("{")
    if setup in ("bad_episodes", "bad_reps"):
        from bench.report.synthetic import write_run

        write_run(runs, "Hopper-v5", "PPO", 1, [1, 2], np.ones(2))
        extra = ["--episodes-table", tmp_path / "missing.csv"] if setup == "bad_episodes" else ["--reps", 0]
    assert _run("--runs", runs, "--report-dir", tmp_path / "out", *extra) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and msg in err and err.count("\n") == 1
    assert not (tmp_path / "out" / "report.md").exists()


def test_command_module_imports_nothing_heavy():
    code = ("import sys, argparse, bench.commands.report as r; p = argparse.ArgumentParser(); "
            "r.add_parser(p.add_subparsers()); "
            "print(sorted(m for m in ('matplotlib', 'pandas', 'rliable', 'scipy', 'numpy') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "[]"
