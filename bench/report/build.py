"""Wire data -> stats -> plots into a report (its tables, figures and the blocks of its text).

``compute_report`` loads and computes everything and returns a :class:`Report`
(tables as tidy DataFrames, figures as matplotlib Figures, notes); it writes
nothing.  :func:`bench.report.render.write_report` is the only function in
bench.report that writes files.

From Python::

    from bench.report.build import compute_report
    from bench.report.render import write_report
    rep = compute_report("results", reps=50000)
    rep.tables["aggregate_metrics"]          # tidy DataFrame
    rep.figures["learning_curves"]           # matplotlib Figure
    write_report(rep, "reports")
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from bench.errors import UserError
from bench.report.layout import blocks as layout_blocks, small_n_warning  # noqa: F401 (small_n_warning: re-exported)


@dataclass
class Report:
    runs_dir: Path
    episodes_path: Path | None
    settings: dict
    tables: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    blocks: list = field(default_factory=list)

    @property
    def score_source(self) -> str:
        """One line saying which scores the report used (printed by ``bench report``)."""
        return self.describe_scores(str)

    def describe_scores(self, name=str) -> str:
        """:attr:`score_source` with its paths named by ``name`` (the report's header: shown_path)."""
        runs = self.tables.get("scores")
        if self.episodes_path is not None:
            n = int((runs["source"] == "test episodes").sum()) if runs is not None and len(runs) else 0
            rest = len(runs) - n if runs is not None else 0
            return (f"scores: test episodes from {name(self.episodes_path)} ({n} runs)"
                    + (f"; {rest} runs absent from it scored by their last periodic evaluation" if rest else ""))
        looked = ", ".join(name(p) for p in self.settings.get("episodes_looked", []))
        return ("scores: last periodic evaluation of each run (eval.csv), no episodes table"
                + (f" (looked for {looked})" if looked else "")
                + "; run `bench evaluate` or pass --episodes-table FILE")


# ---------------------------------------------------------------------------------------------- compute
def _per_run_points(scores, tasks):
    """Per-run normalised scores on the tasks, for the small-n table: env, algo, seed, normalised."""
    sub = scores[scores["env"].isin(tasks)].dropna(subset=["normalised"])
    return sub[["env", "algo", "seed", "score", "normalised"]].sort_values(["algo", "env", "seed"],
                                                                         ignore_index=True)


def throughput_table(runs):
    """Median / min / max env steps per second and summed wall hours per (env, algo), from the runs table."""
    import pandas as pd

    df = runs.dropna(subset=["steps_per_s"]) if "steps_per_s" in runs else runs.iloc[0:0]
    cols = ["env", "algo", "runs", "median steps/s", "min steps/s", "max steps/s", "wall h (all runs)"]
    if not len(df):
        return pd.DataFrame(columns=cols)
    g = df.groupby(["env", "algo"])
    out = pd.DataFrame({"runs": g["steps_per_s"].size(),
                        "median steps/s": g["steps_per_s"].median().round(0).astype(int),
                        "min steps/s": g["steps_per_s"].min().round(0).astype(int),
                        "max steps/s": g["steps_per_s"].max().round(0).astype(int),
                        "wall h (all runs)": (g["wall_time_s"].sum() / 3600).round(2)}).reset_index()
    return out[cols]


def resolve_episodes(runs_dir: Path, episodes):
    """``episodes``: a path, ``None`` (look in the default places) or ``False`` (none)."""
    from bench.report.data import default_episodes_path

    if episodes is False:
        return None
    if episodes is None:
        return default_episodes_path(runs_dir)
    return Path(episodes)


def compute_report(runs_dir, *, episodes=None, references=None, reps: int = 50000, fast_reps: int = 2000,
                   seed: int = 0, curve_stat: str = "iqm", include_incomplete: bool = False,
                   max_curve_points: int = 200, on_stage=None) -> Report:
    """Load run folders (and an episodes table), compute every table and figure. Writes nothing.

    ``reps``: bootstrap repetitions for the aggregate metrics.  ``fast_reps``
    (capped at ``reps``): for probability of improvement, performance profiles and
    the per-step learning-curve bands, as rliable's README does (2000).
    ``on_stage(name, seconds)`` is called as each stage ends (``bench report``'s progress lines).
    """
    import pandas as pd

    from bench.report import data as D
    from bench.report import plots as P
    from bench.report import stats as S
    from bench.report.references import load_references, reference_table

    if reps < 1 or fast_reps < 1:
        raise UserError("reps and fast_reps must be positive integers (e.g. reps 50000)",
                        settings=["reps", "fast_reps"])
    fast_reps = min(fast_reps, reps)
    t_all = time.perf_counter()
    timings = {}

    def _stage(name: str, t0: float) -> None:
        timings[name] = time.perf_counter() - t0
        if on_stage is not None:
            on_stage(name, timings[name])

    runs_dir = Path(runs_dir)
    ep_path = resolve_episodes(runs_dir, episodes)
    refs = references if isinstance(references, dict) else load_references(references)

    t = time.perf_counter()
    runset = D.load_runs(runs_dir, include_incomplete=include_incomplete)
    eps = D.load_episodes(ep_path) if ep_path is not None else None
    _stage("load", t)
    if not len(runset.runs) and (eps is None or not len(eps)):
        n = len(runset.problems)
        raise UserError(f"no usable run under {runs_dir} ({n} broken or missing); "
                        "pass runs the folder `bench train --out` wrote (it holds <env>/<algo>/seed<k>/)",
                        settings=["runs"])

    rep = Report(runs_dir=runs_dir, episodes_path=ep_path, settings=dict(
        reps=reps, fast_reps=fast_reps, seed=seed, curve_stat=curve_stat, include_incomplete=include_incomplete,
        confidence=S.CONFIDENCE,
        episodes_looked=[] if episodes is not None else [str(p) for p in D.episode_candidates(runs_dir)]))
    T, F, N = rep.tables, rep.figures, rep.notes
    T["runs"] = runset.runs
    T["problems"] = runset.problems
    colors = P.algo_colors(list(runset.runs["algo"]) + (list(eps["algo"]) if eps is not None else []))

    N["runs"] = []
    if runset.skipped_tuning:
        N["runs"].append(f"{runset.skipped_tuning} run folder(s) of `bench tune` (under tune-*/ folders) not "
                         "included; pass --runs one of those folders to report on them")
    # learning curves
    t = time.perf_counter()
    aligned, N["curves"] = S.align_curves(runset.curves, max_points=max_curve_points)
    T["curves"] = S.curve_intervals(aligned, stat=curve_stat, reps=fast_reps, seed=seed)
    _stage("curves", t)
    if len(T["curves"]):
        F["learning_curves"] = P.plot_learning_curves(T["curves"], colors=colors)
    T["success_curves"] = S.success_curves(runset.curves)
    if len(T["success_curves"]):
        F["success_curves"] = P.plot_success_curves(T["success_curves"], colors=colors)
    T["throughput"] = throughput_table(runset.runs)

    # per-run scores, normalisation, aggregates
    t = time.perf_counter()
    scores = S.run_scores(runset.curves, eps)
    envs = sorted(scores["env"].unique())
    T["references"] = reference_table(refs, envs)
    scores = S.normalise_scores(scores, refs)
    T["scores"] = scores
    T["score_summary"] = S.score_summary(scores)
    score_dict, tasks, N["aggregates"] = S.score_matrices(scores)
    rep.settings["tasks"] = tasks
    _stage("scores", t)
    if len(scores):
        t = time.perf_counter()
        T["per_task_metrics"], T["per_task_improvement"] = S.per_task(scores, reps=fast_reps, seed=seed)
        _stage("per_task", t)
    if score_dict:
        t = time.perf_counter()
        agg = S.aggregate_metrics(score_dict, reps=reps, seed=seed)
        _stage("aggregate_metrics", t)
        # best first (by IQM): tables read top-down, and P(X > Y) pairs put the better one as X
        order = list(agg[agg.metric == "iqm"].sort_values("estimate", ascending=False, kind="stable")["algo"])
        score_dict = {a: score_dict[a] for a in order}
        agg["_o"] = agg["algo"].map(order.index)
        T["aggregate_metrics"] = agg.sort_values("_o", kind="stable").drop(columns="_o").reset_index(drop=True)
        F["aggregate_metrics"] = P.plot_aggregate_metrics(T["aggregate_metrics"], colors=colors, points=score_dict)
        rep.settings["min_runs"] = min(v.shape[0] for v in score_dict.values())
        if rep.settings["min_runs"] < S.SMALL_N:
            T["per_run_scores"] = _per_run_points(scores, tasks)
        t = time.perf_counter()
        T["performance_profiles"] = S.performance_profiles(score_dict, reps=fast_reps, seed=seed)
        _stage("performance_profiles", t)
        F["performance_profiles"] = P.plot_performance_profiles(T["performance_profiles"], colors=colors)
        if len(score_dict) > 1:
            t = time.perf_counter()
            T["probability_of_improvement"] = S.probability_of_improvement(score_dict, reps=fast_reps, seed=seed)
            _stage("probability_of_improvement", t)
            F["probability_of_improvement"] = P.plot_probability_of_improvement(
                T["probability_of_improvement"], colors=colors)

    # test episodes and success by task parameter
    N["episodes"] = []
    if eps is not None and len(eps):
        t = time.perf_counter()
        T["episode_summary"] = S.episode_summary(eps)
        if "is_success" in eps and eps["is_success"].notna().any():
            T["success_overall"] = S.success_overall(eps)
            frames = []
            for param in D.task_parameters(eps):
                s = S.success_by_parameter(eps, param)
                if len(s):
                    frames.append(s)
                    F[f"success_by_{param}"] = P.plot_success_by_parameters(s, colors=colors)
            if frames:
                T["success_by_parameter"] = pd.concat(frames, ignore_index=True)
            else:
                N["episodes"].append("the episodes table has is_success but no numeric task parameter column")
        else:
            N["episodes"].append("the episodes table has no is_success column: no success rates")
        _stage("episodes", t)
    timings["total_compute"] = time.perf_counter() - t_all
    rep.timings = timings
    rep.blocks = layout_blocks(rep)
    return rep
