"""Interval estimates: rliable's stratified bootstrap with a fixed seed, tidy results.

Every function takes tidy DataFrames or score matrices and returns a tidy
DataFrame; nothing here plots or writes files.

Reproducibility: every interval estimate is computed inside :func:`bench.report.bootstrap.seeded`,
separately for every algorithm (or pair, or curve), so adding an algorithm to a report does not
change the intervals of the others (why, and how to reproduce one: :mod:`bench.report.bootstrap`).

Intervals are 95 % percentile intervals throughout.

Modules: :mod:`~bench.report.bootstrap` (the seeded bootstrap), :mod:`~bench.report.curves`
(learning and success curves) and :mod:`~bench.report.summaries` (success rates, score and episode
summaries); their names are importable from here as before.
"""

from __future__ import annotations

import numpy as np

from bench.report import metrics as M
from bench.report.bootstrap import CONFIDENCE, interval, seeded  # noqa: F401 (CONFIDENCE, seeded: re-exported)
from bench.report.curves import align_curves, curve_intervals, success_curves  # noqa: F401
from bench.report.summaries import episode_summary, score_summary, success_by_parameter, success_overall  # noqa: F401

SMALL_N = 5
"""Fewer runs than this per algorithm (and task): rliable's guidance is that bootstrap intervals
are not reliable; the report says so next to every interval and shows the per-run points."""


# --------------------------------------------------------------------------- scores per run
def run_scores(curves, episodes=None):
    """One score per run: env, algo, seed, score, n_episodes, mean_length, mean_distance, source.

    Without ``episodes``: the mean return of the run's LAST evaluation (the eval.csv
    rows at its largest ``timesteps``).  With an episodes table (``bench evaluate``):
    the mean return of the run's test episodes (all of them, a sweep included);
    runs that appear only in the curves keep their last-evaluation score.
    ``mean_length``: mean episode length of the same episodes; ``mean_distance``: mean
    forward distance of the test episodes (NaN for last-evaluation scores: eval.csv has none,
    and for envs that expose no forward position).
    """
    import pandas as pd

    cols = ["env", "algo", "seed", "score", "n_episodes", "mean_length", "mean_distance", "source"]
    parts = []
    if curves is not None and len(curves):
        last = curves.groupby(["env", "algo", "seed"])["timesteps"].transform("max")
        tail = curves[curves["timesteps"] == last]
        g = tail.groupby(["env", "algo", "seed"], as_index=False).agg(
            score=("return", "mean"), n_episodes=("return", "size"), t=("timesteps", "max"),
            mean_length=("length", "mean"))
        g["mean_distance"] = np.nan
        g["source"] = g["t"].map(lambda t: f"last evaluation ({int(t)} steps)")
        parts.append(g[cols])
    if episodes is not None and len(episodes):
        e = episodes.dropna(subset=["seed"])
        e = e.assign(length=pd.to_numeric(e["length"], errors="coerce") if "length" in e else np.nan,
                     distance=pd.to_numeric(e["distance"], errors="coerce") if "distance" in e else np.nan)
        e = e.groupby(["env", "algo", "seed"], as_index=False).agg(
            score=("return", "mean"), n_episodes=("return", "size"), mean_length=("length", "mean"),
            mean_distance=("distance", "mean"))
        e["seed"] = e["seed"].astype(int)
        e["source"] = "test episodes"
        parts.insert(0, e[cols])  # test episodes take precedence
    if not parts:
        return pd.DataFrame(columns=cols)
    out = pd.concat(parts, ignore_index=True)
    out["seed"] = out["seed"].astype(int)
    out = out.drop_duplicates(["env", "algo", "seed"], keep="first")
    return out.sort_values(["env", "algo", "seed"], ignore_index=True)


def normalise_scores(scores, references: dict):
    """Add random, reference and ``normalised`` = (score - random) / (reference - random) (NaN: no reference)."""
    from bench.report.references import lookup

    out = scores.copy()
    rand, ref = [], []
    for env in out["env"]:
        row, _ = lookup(references, env)
        rand.append(row["random"] if row else np.nan)
        ref.append(row["reference"] if row else np.nan)
    out["random"], out["reference"] = rand, ref
    out["normalised"] = (out["score"] - out["random"]) / (out["reference"] - out["random"])
    return out


def score_matrices(normalised, algos=None):
    """``({algo: array (runs, tasks)}, tasks, notes)`` for rliable, from normalised run scores.

    Tasks: the environments with a reference score on which every algorithm has at
    least one run.  rliable needs the same number of runs on every task, so an
    algorithm with more seeds on some environments uses, on each, its lowest
    ``n`` seeds, ``n`` being its smallest seed count over the tasks (noted).
    """
    notes = []
    df = normalised.dropna(subset=["normalised"])
    no_ref = sorted(set(normalised["env"]) - set(df["env"]))
    if no_ref:
        notes.append(f"left out of aggregates (no reference score): {', '.join(no_ref)}")
    algos = list(algos) if algos is not None else sorted(df["algo"].unique())
    algos = [a for a in algos if a in set(df["algo"])]
    if not algos:
        return {}, [], notes
    envs_per_algo = {a: set(df.loc[df["algo"] == a, "env"]) for a in algos}
    tasks = sorted(set.intersection(*envs_per_algo.values()))
    for a in algos:
        extra = sorted(envs_per_algo[a] - set(tasks))
        if extra:
            notes.append(f"{a}: left out of aggregates on {', '.join(extra)} (not every algorithm has runs there)")
    if not tasks:
        notes.append("no environment has runs of every algorithm: no aggregate metrics")
        return {}, [], notes
    out = {}
    for a in algos:
        cols = [df[(df["algo"] == a) & (df["env"] == t)].sort_values("seed")["normalised"].to_numpy()
                for t in tasks]
        n = min(len(c) for c in cols)
        if any(len(c) > n for c in cols):
            notes.append(f"{a}: {n} runs per environment used (its lowest {n} seeds), "
                         f"seed counts were {dict(zip(tasks, map(len, cols)))}")
        out[a] = np.stack([c[:n] for c in cols], axis=1)
    return out, tasks, notes


# --------------------------------------------------------------------------- aggregate metrics
def aggregate_metrics(score_dict: dict, reps: int = 50000, seed: int = 0):
    """Median, IQM, mean and optimality gap with 95 % stratified-bootstrap intervals.

    Tidy: algo, metric, estimate, lower, upper, n_runs, n_tasks, reps.
    """
    import pandas as pd

    rows = []
    for algo, scores in score_dict.items():
        point, ci = interval(scores, M.aggregates, reps, seed)
        for i, name in enumerate(M.AGGREGATE_METRICS):
            rows.append(dict(algo=algo, metric=name, estimate=point[i], lower=ci[0, i], upper=ci[1, i],
                             n_runs=scores.shape[0], n_tasks=scores.shape[1], reps=reps))
    return pd.DataFrame(rows, columns=["algo", "metric", "estimate", "lower", "upper", "n_runs", "n_tasks", "reps"])


def probability_of_improvement(score_dict: dict, reps: int = 2000, seed: int = 0):
    """P(X > Y) for every pair of algorithms (X before Y in ``score_dict``'s order).

    rliable's independent stratified bootstrap over each algorithm's runs.
    Tidy: algo_x, algo_y, estimate, lower, upper, reps.  P(Y > X) = 1 - P(X > Y).
    """
    import pandas as pd

    algos = list(score_dict)
    rows = []
    for i, x in enumerate(algos):
        for y in algos[i + 1:]:
            point, ci = interval([score_dict[x], score_dict[y]], M.probability_of_improvement, reps, seed)
            rows.append(dict(algo_x=x, algo_y=y, estimate=float(point), lower=float(ci.ravel()[0]),
                             upper=float(ci.ravel()[1]), reps=reps, n_x=score_dict[x].shape[0],
                             n_y=score_dict[y].shape[0]))
    return pd.DataFrame(rows, columns=["algo_x", "algo_y", "estimate", "lower", "upper", "reps", "n_x", "n_y"])


def per_task(scores, reps: int = 2000, seed: int = 0):
    """Per-environment comparison on raw returns (no normalisation needed within one task).

    Returns ``(metrics, improvement)``. ``metrics``: env, algo, n_runs, mean, lower, upper, iqm,
    iqm_lower, iqm_upper, min, max: the mean and IQM over the runs (seeds) with 95 % bootstrap
    intervals (rliable's stratified bootstrap on a one-task ``(runs, 1)`` matrix = a plain bootstrap
    over seeds). ``improvement``: env, algo_x, algo_y, estimate, lower, upper, n_x, n_y:
    P(X > Y) on that env, X the algorithm with the higher mean. Every env with a score, normalised
    or not (the Laikago tasks too).
    """
    import pandas as pd

    rows, pairs = [], []
    i_mean, i_iqm = M.AGGREGATE_METRICS.index("mean"), M.AGGREGATE_METRICS.index("iqm")
    for env, g in scores.groupby("env", sort=True):
        mats = {a: gg.sort_values("seed")["score"].to_numpy(dtype=float)[:, None]
                for a, gg in g.groupby("algo", sort=True)}
        for a, m in mats.items():
            point, ci = interval(m, M.aggregates, reps, seed)
            rows.append(dict(env=env, algo=a, n_runs=m.shape[0], mean=point[i_mean], lower=ci[0, i_mean],
                             upper=ci[1, i_mean], iqm=point[i_iqm], iqm_lower=ci[0, i_iqm],
                             iqm_upper=ci[1, i_iqm], min=float(m.min()), max=float(m.max())))
        order = sorted(mats, key=lambda a: -float(mats[a].mean()))
        for i, x in enumerate(order):
            for y in order[i + 1:]:
                point, ci = interval([mats[x], mats[y]], M.probability_of_improvement, reps, seed)
                pairs.append(dict(env=env, algo_x=x, algo_y=y, estimate=float(point), lower=float(ci.ravel()[0]),
                                  upper=float(ci.ravel()[1]), n_x=mats[x].shape[0], n_y=mats[y].shape[0]))
    metrics = pd.DataFrame(rows, columns=["env", "algo", "n_runs", "mean", "lower", "upper", "iqm", "iqm_lower",
                                          "iqm_upper", "min", "max"])
    improvement = pd.DataFrame(pairs, columns=["env", "algo_x", "algo_y", "estimate", "lower", "upper", "n_x", "n_y"])
    return metrics, improvement


def pair_verdict(improvement, x: str, y: str, env: str | None = None):
    """Does X beat Y? From a P(X > Y) table (``probability_of_improvement`` or, with ``env``,
    ``per_task``'s improvement table), in either order of the pair: ``(word, p, lower, upper)``
    with P(X > Y) and its interval, ``word`` "holds" when the interval lies above 0.5, "reversed"
    when below, else "not separated"; ``None`` when the table has no such pair."""
    rows = improvement if env is None else improvement[improvement["env"] == env]
    row = rows[((rows["algo_x"] == x) & (rows["algo_y"] == y)) | ((rows["algo_x"] == y) & (rows["algo_y"] == x))]
    if not len(row):
        return None
    r = row.iloc[0]
    if r["algo_x"] == x:
        p, lo, hi = float(r["estimate"]), float(r["lower"]), float(r["upper"])
    else:
        p, lo, hi = 1 - float(r["estimate"]), 1 - float(r["upper"]), 1 - float(r["lower"])
    return ("holds" if lo > 0.5 else "reversed" if hi < 0.5 else "not separated"), p, lo, hi


def performance_profiles(score_dict: dict, taus=None, reps: int = 2000, seed: int = 0):
    """Score distributions: fraction of runs with normalised score > tau, with 95 % intervals.

    Tidy: algo, tau, fraction, lower, upper, reps.  Default ``taus``: 101 points fitted to the
    data, from the lowest to the highest score with 5 % of their span beyond each end (so
    the profile starts at 1 and ends at 0), never a fixed 0-1.25 range.
    """
    import pandas as pd

    if taus is None:
        lo = min(float(np.min(s)) for s in score_dict.values())
        hi = max(float(np.max(s)) for s in score_dict.values())
        pad = 0.05 * (hi - lo) if hi > lo else max(0.05 * abs(hi), 0.05)
        taus = np.linspace(lo - pad, hi + pad, 101)
    taus = np.asarray(taus, dtype=float)
    frames = []
    for algo, scores in score_dict.items():
        point, ci = interval(scores, lambda s: M.score_distribution(s, taus), reps, seed)
        frames.append(pd.DataFrame(dict(algo=algo, tau=taus, fraction=point, lower=ci[0], upper=ci[1], reps=reps)))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["algo", "tau", "fraction", "lower", "upper", "reps"])
