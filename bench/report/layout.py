"""The report's prose layout: the blocks of text, tables and figures, in reading order, that
:mod:`bench.report.render` writes as Markdown and HTML, from a computed report's tables and
settings (:func:`blocks`); and the display tables (estimates with their intervals and small-n
warnings) beside them.  Computes no statistic: :func:`bench.report.build.compute_report` does.
"""

from __future__ import annotations

import datetime as _dt

from bench.paths import shown_path
from bench.report.format import ci as _ci


# ---------------------------------------------------------------------------------------------- display tables
def small_n_warning(n: int) -> str:
    """The warning that goes next to every interval computed from fewer than SMALL_N runs ('' otherwise)."""
    from bench.report.stats import SMALL_N

    if n >= SMALL_N:
        return ""
    return (f"only {n} run{'s' if n != 1 else ''} (< {SMALL_N}): not a reliable interval (rliable's guidance); "
            "see the per-run points")


def _display_aggregates(agg):
    import pandas as pd

    if not len(agg):
        return agg
    wide = {}
    for (algo, metric), g in agg.groupby(["algo", "metric"], sort=False):
        r = g.iloc[0]
        wide.setdefault(algo, {"algo": algo, "runs x tasks": f"{r.n_runs} x {r.n_tasks}"})[metric] = _ci(
            r.estimate, r.lower, r.upper)
        wide[algo]["warning"] = small_n_warning(int(r.n_runs))
    out = pd.DataFrame(list(wide.values()))
    return out if out["warning"].astype(bool).any() else out.drop(columns="warning")


def _display_poi(poi):
    import pandas as pd

    out = pd.DataFrame({"X": poi["algo_x"], "Y": poi["algo_y"],
                        "P(X > Y) [95% CI]": [_ci(e, lo, hi) for e, lo, hi in
                                              zip(poi["estimate"], poi["lower"], poi["upper"])]})
    if "n_x" in poi:
        out["warning"] = [small_n_warning(min(int(a), int(b))) for a, b in zip(poi["n_x"], poi["n_y"])]
        if not out["warning"].astype(bool).any():
            out = out.drop(columns="warning")
    return out


def _display_per_task(metrics, improvement):
    """Per-env tables for the report: mean and IQM with intervals; P(X > Y) per env."""
    import pandas as pd

    m = pd.DataFrame({"env": metrics["env"], "algo": metrics["algo"], "runs": metrics["n_runs"],
                      "mean [95% CI]": [_ci(e, lo, hi) for e, lo, hi in
                                        zip(metrics["mean"], metrics["lower"], metrics["upper"])],
                      "IQM [95% CI]": [_ci(e, lo, hi) for e, lo, hi in
                                       zip(metrics["iqm"], metrics["iqm_lower"], metrics["iqm_upper"])],
                      "min": metrics["min"], "max": metrics["max"],
                      "warning": [small_n_warning(int(n)) for n in metrics["n_runs"]]})
    if not m["warning"].astype(bool).any():
        m = m.drop(columns="warning")
    poi = _display_poi(improvement)
    poi.insert(0, "env", list(improvement["env"]))
    return m, poi


def _display_success(s, value_col=None):
    import pandas as pd

    out = pd.DataFrame({"env": s["env"], "algo": s["algo"]})
    if value_col:
        out[value_col] = s["value"]
    out["successes / episodes"] = [f"{int(k)} / {int(n)}" for k, n in zip(s["successes"], s["episodes"])]
    out["rate [95% Wilson]"] = [_ci(r, lo, hi) for r, lo, hi in zip(s["rate"], s["lower"], s["upper"])]
    return out


# ---------------------------------------------------------------------------------------------- blocks
def _count(problems, kind: str) -> int:
    return int((problems["kind"] == kind).sum()) if len(problems) else 0


def blocks(rep) -> list:
    """The report (a computed :class:`bench.report.build.Report`) as a list of blocks: (kind, payload)
    with kind in h1 h2 h3 p ul table figure."""
    from bench.report.stats import SMALL_N as S_SMALL_N

    T, N, st = rep.tables, rep.notes, rep.settings
    b = []
    b.append(("h1", "Benchmark report"))
    now = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    b.append(("ul", [
        f"runs folder: `{shown_path(rep.runs_dir)}`; {rep.describe_scores(shown_path)}",
        f"generated {now}; {len(T['runs'])} runs used; left out: {_count(T['problems'], 'broken')} broken, "
        f"{_count(T['problems'], 'incomplete')} incomplete, {_count(T['problems'], 'missing')} missing",
        f"bootstrap: rliable stratified bootstrap over runs (seeds), 95% percentile intervals, "
        f"{st['reps']} repetitions for aggregate metrics, {st['fast_reps']} for probability of improvement, "
        f"performance profiles and learning-curve bands; NumPy global RNG seeded {st['seed']} before each estimate",
    ]))

    # runs and problems
    b.append(("h2", "Runs"))
    runs = T["runs"]
    if len(runs):
        grid = runs.pivot_table(index="env", columns="algo", values="seed", aggfunc="count", fill_value=0)
        grid = grid.reset_index()
        grid.columns.name = None
        from bench.evaluate import COUNTED_STATUSES

        b.append(("p", f"Usable runs (status {' or '.join(f'`{s}`' for s in COUNTED_STATUSES)}, the rule "
                       "`bench evaluate` applies too) per environment and algorithm:"))
        b.append(("table", grid, "runs_grid"))
        if len(T["throughput"]):
            b.append(("p", "Training throughput per environment and algorithm, from the run manifests: env steps "
                           "per wall-clock second over each run's sessions (periodic evaluations and checkpoints "
                           "included), median and range over runs, and the wall time of all runs together. It "
                           "depends on the machine and on what else ran on it (the manifests name the host):"))
            b.append(("table", T["throughput"], "throughput"))
    probs = T["problems"]
    if len(probs):
        b.append(("p", f"**{len(probs) - _count(probs, 'used')} run(s) missing, broken or incomplete** (kind "
                       "`broken`, `incomplete` or `missing`: left out of every figure and table; kind `used`: a "
                       "warning about a run that is used):"))
        b.append(("table", probs[["run_dir", "kind", "problem"]], "problems"))
    else:
        b.append(("p", "No missing or broken runs."))
    if N.get("runs"):
        b.append(("ul", N["runs"]))

    # learning curves
    b.append(("h2", "Learning curves"))
    if "learning_curves" in rep.figures:
        stat = st["curve_stat"].upper()
        b.append(("p", f"Evaluation return (mean over each evaluation's episodes, deterministic policy) against "
                       f"environment steps; line = {stat} across seeds, band = 95% stratified-bootstrap interval "
                       f"over seeds (rliable interval estimates, the same seed resample at every step, "
                       f"{st['fast_reps']} repetitions). Alignment: each seed's curve is linearly interpolated "
                       "onto the union of the seeds' evaluation steps within the span every seed covers "
                       "(no extrapolation; where seeds share their evaluation steps the points are the eval.csv "
                       "means exactly). Data: `tables/curves.csv`."))
        b.append(("figure", "learning_curves", "Learning curves per environment"))
    else:
        b.append(("p", "No evaluation data."))
    if "success_curves" in rep.figures:
        b.append(("p", "Success rate of the evaluation episodes against environment steps, for the environments "
                       "whose eval.csv records `is_success` (deterministic policy; the episodes of every seed "
                       "pooled at each evaluation step; band = 95% Wilson interval over those episodes, which "
                       "says nothing about another seed). Data: `tables/success_curves.csv`."))
        b.append(("figure", "success_curves", "Success rate during training"))
    if N.get("curves"):
        b.append(("ul", N["curves"]))

    # scores and normalisation
    b.append(("h2", "Scores and normalisation"))
    src = ("the mean return of its test episodes from the episodes table (runs absent from it: the mean of "
           "their last evaluation)" if rep.episodes_path else
           "the mean return of the episodes of its last evaluation in eval.csv")
    b.append(("p", f"Score per run = {src}. Normalised score = (score - random) / (reference - random): "
                   "a uniformly random policy scores 0, the named reference return scores 1. References and "
                   "sources: `bench/data/reference_scores.yaml`."))
    b.append(("table", T["references"][["env", "random", "reference", "reference_source", "random_note"]],
              "references"))
    b.append(("p", "Per environment and algorithm (raw returns across seeds):"))
    b.append(("table", T["score_summary"], "score_summary"))
    if "per_task_metrics" in T and len(T["per_task_metrics"]):
        b.append(("h2", "Per environment"))
        b.append(("p", "Each environment on its own, on raw scores (no normalisation needed within one task): "
                       "mean and IQM over runs (seeds) with 95% bootstrap intervals over runs (rliable "
                       f"`get_interval_estimates` on a one-task matrix, {st['fast_reps']} repetitions), and "
                       "P(X > Y) per environment with X the algorithm of higher mean (independent bootstrap over "
                       "each algorithm's runs). With few runs an interval only spans the runs' own values: read "
                       "min and max beside it. Data: `tables/per_task_metrics.csv`, "
                       "`tables/per_task_improvement.csv`."))
        shown, poi = _display_per_task(T["per_task_metrics"], T["per_task_improvement"])
        b.append(("table", shown, "per_task"))
        if len(poi):
            b.append(("table", poi, "per_task_poi"))

    # aggregates
    b.append(("h2", "Aggregate metrics"))
    if "aggregate_metrics" in T:
        b.append(("p", f"Normalised scores on {', '.join(st['tasks'])}. Median and mean of the per-task mean "
                       "scores, IQM (25% trimmed mean of all runs pooled) and optimality gap (1 - mean of "
                       "min(score, 1)); lower gap is better. 95% stratified-bootstrap intervals (runs resampled "
                       f"within each task), rliable `get_interval_estimates`, {st['reps']} repetitions."))
        if st.get("min_runs", 99) < S_SMALL_N:
            b.append(("p", f"**Warning: fewer than {S_SMALL_N} runs per algorithm (as few as {st['min_runs']}).** "
                           "rliable's guidance: with so few runs the bootstrap intervals below are not reliable "
                           "confidence intervals (with 2 runs an interval only spans the two runs' values). Every "
                           "interval from fewer than 5 runs is marked, and the per-run scores are listed and "
                           "drawn as points: read those."))
        b.append(("table", _display_aggregates(T["aggregate_metrics"]), "aggregate_metrics"))
        if "per_run_scores" in T:
            b.append(("p", "Per-run scores (normalised) behind those intervals:"))
            b.append(("table", T["per_run_scores"], "per_run_scores"))
        if N.get("aggregates"):
            b.append(("ul", N["aggregates"]))
        b.append(("figure", "aggregate_metrics", "Aggregate metrics with 95% intervals"))
        b.append(("h2", "Performance profiles"))
        b.append(("p", "Fraction of runs (all tasks pooled) whose normalised score exceeds tau, with 95% "
                       f"stratified-bootstrap bands (rliable `create_performance_profile`, {st['fast_reps']} "
                       "repetitions). Data: `tables/performance_profiles.csv`."))
        b.append(("figure", "performance_profiles", "Performance profiles"))
        if "probability_of_improvement" in T:
            b.append(("h2", "Probability of improvement"))
            b.append(("p", "P(X > Y): the probability that a run of X scores higher than a run of Y on a random "
                           "task (Mann-Whitney U / (n_X n_Y) per task, ties count 1/2, averaged over tasks), with "
                           f"95% independent stratified-bootstrap intervals ({st['fast_reps']} repetitions, "
                           "rliable's README practice for this metric). Algorithms in order of IQM, so X is the one "
                           "with the higher IQM; P(Y > X) = 1 - P(X > Y)."))
            b.append(("table", _display_poi(T["probability_of_improvement"]), "probability_of_improvement"))
            b.append(("figure", "probability_of_improvement", "Probability of improvement"))
    else:
        b.append(("p", "No aggregate metrics."))
        if N.get("aggregates"):
            b.append(("ul", N["aggregates"]))

    # episodes
    if rep.episodes_path is not None:
        b.append(("h2", "Test episodes"))
        no_dist = []
        if "episode_summary" in T and "mean_distance" in T["episode_summary"]:
            es = T["episode_summary"]
            no_dist = sorted(set(es.loc[es["mean_distance"].isna(), "env"]))
        b.append(("p", f"From `{shown_path(rep.episodes_path)}` (`bench evaluate`). Return beside episode length (steps) and "
                       "forward distance (the env's forward position at the end of the episode minus at its "
                       "start); seed_std uses ddof=1."
                       + (f" No forward distance for {', '.join(no_dist)}: the env exposes no forward position."
                          if no_dist else "")))
        if "episode_summary" in T:
            b.append(("table", T["episode_summary"], "episode_summary"))
        if "success_overall" in T:
            b.append(("h3", "Success rate"))
            b.append(("p", "Successes over episodes, pooled over seeds; 95% Wilson score intervals (binomial; "
                           "they treat episodes as independent, so they do not include between-seed variation)."))
            b.append(("table", _display_success(T["success_overall"]), "success_overall"))
        if "success_by_parameter" in T:
            sp = T["success_by_parameter"]
            for param, g in sp.groupby("param", sort=True):
                b.append(("h3", f"Success by {param}"))
                binned = bool((g["bin_lower"] != g["bin_upper"]).any())
                b.append(("p", f"Success rate against `{param}`, one line per algorithm, episodes pooled over "
                               "seeds, 95% Wilson intervals"
                               + (" (more than 20 distinct values: 10 equal-width bins, plotted at their centres)"
                                  if binned else " (one point per distinct value)") + "."))
                b.append(("figure", f"success_by_{param}", f"Success rate by {param}"))
                b.append(("table", _display_success(g, value_col=param), f"success_by_{param}"))
        if N.get("episodes"):
            b.append(("ul", N["episodes"]))

    b.append(("h2", "Files"))
    b.append(("p", "Tables: `tables/*.csv` (tidy, full precision) and `tables/*.md`; figures: `figures/*.png` and "
                   "`figures/*.svg`."))
    return b
