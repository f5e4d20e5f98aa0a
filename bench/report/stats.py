"""Interval estimates: rliable's stratified bootstrap with a fixed seed, tidy results.

Every function takes tidy DataFrames or score matrices and returns a tidy
DataFrame; nothing here plots or writes files.

Reproducibility.  rliable 1.2's ``StratifiedBootstrap`` draws its resampling
indices from NumPy's *global* RNG (``np.random.choice``), so its
``random_state`` argument does not fix them.  Each interval estimate is
therefore computed inside :func:`seeded`, which seeds the global RNG with
``seed`` and restores the previous state afterwards, separately for every
algorithm (or pair, or curve): adding an algorithm to a report does not change
the intervals of the others, and ``np.random.seed(seed)`` followed by
``rliable.library.get_interval_estimates({algo: scores}, ...)`` reproduces any
one of them exactly.

Intervals are 95 % percentile intervals throughout.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

import numpy as np

from bench.tables import SEED_STD_COL, STD_COL, STD_DDOF
from bench.report import metrics as M

CONFIDENCE = 0.95
SMALL_N = 5
"""Fewer runs than this per algorithm (and task): rliable's guidance is that bootstrap intervals
are not reliable; the report says so next to every interval and shows the per-run points."""


@contextlib.contextmanager
def seeded(seed: int) -> Iterator[None]:
    """Seed NumPy's global RNG for the block (rliable's bootstrap uses it), then restore it."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def _interval(scores, func, reps: int, seed: int):
    """Point estimate and (lower, upper) of ``func`` by rliable's stratified bootstrap.

    ``scores``: an array (runs x tasks x ...) for ``StratifiedBootstrap``, or a
    list of arrays for ``StratifiedIndependentBootstrap`` (probability of improvement).
    """
    import warnings

    from rliable import library as rly

    with seeded(seed), warnings.catch_warnings():
        # arch warns when a bootstrap statistic is constant (e.g. every run scores the same)
        warnings.simplefilter("ignore", RuntimeWarning)
        point, ci = rly.get_interval_estimates({"x": scores}, func, reps=reps,
                                               confidence_interval_size=CONFIDENCE)
    return np.asarray(point["x"], dtype=float), np.asarray(ci["x"], dtype=float)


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
        point, ci = _interval(scores, M.aggregates, reps, seed)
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
            point, ci = _interval([score_dict[x], score_dict[y]], M.probability_of_improvement, reps, seed)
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
            point, ci = _interval(m, M.aggregates, reps, seed)
            rows.append(dict(env=env, algo=a, n_runs=m.shape[0], mean=point[i_mean], lower=ci[0, i_mean],
                             upper=ci[1, i_mean], iqm=point[i_iqm], iqm_lower=ci[0, i_iqm],
                             iqm_upper=ci[1, i_iqm], min=float(m.min()), max=float(m.max())))
        order = sorted(mats, key=lambda a: -float(mats[a].mean()))
        for i, x in enumerate(order):
            for y in order[i + 1:]:
                point, ci = _interval([mats[x], mats[y]], M.probability_of_improvement, reps, seed)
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
        point, ci = _interval(scores, lambda s: M.score_distribution(s, taus), reps, seed)
        frames.append(pd.DataFrame(dict(algo=algo, tau=taus, fraction=point, lower=ci[0], upper=ci[1], reps=reps)))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["algo", "tau", "fraction", "lower", "upper", "reps"])


# --------------------------------------------------------------------------- learning curves
def success_curves(curves):
    """Success rate of the evaluation episodes against env steps, for envs whose eval.csv has
    ``is_success``: per (env, algo, timesteps) the episodes of every seed pooled, rate and 95 %
    Wilson interval (over episodes; it says nothing about other seeds). Tidy: env, algo, timesteps,
    successes, episodes, n_seeds, estimate, lower, upper, stat."""
    import pandas as pd

    cols = ["env", "algo", "timesteps", "successes", "episodes", "n_seeds", "estimate", "lower", "upper", "stat"]
    if curves is None or "is_success" not in curves or not curves["is_success"].notna().any():
        return pd.DataFrame(columns=cols)
    c = curves.dropna(subset=["is_success"])
    r = c.groupby(["env", "algo", "timesteps"], as_index=False).agg(
        successes=("is_success", "sum"), episodes=("is_success", "size"), n_seeds=("seed", "nunique"))
    r["successes"] = r["successes"].astype(int)
    r["estimate"] = r["successes"] / r["episodes"]
    r["lower"], r["upper"] = M.wilson_interval(r["successes"], r["episodes"])
    r["stat"] = "success rate"
    return r[cols]


def align_curves(curves, max_points: int = 200):
    """Per (env, algo): each seed's curve (mean return over the episodes of each
    evaluation) linearly interpolated onto a common grid.

    Grid: the sorted union of the seeds' evaluation steps inside the span every seed
    covers (latest first evaluation .. earliest last evaluation), so nothing is
    extrapolated; where seeds share their evaluation steps the values are exactly the
    eval.csv means.  More than ``max_points`` steps: an evenly spaced subset of them.
    Returns (aligned, notes); aligned is tidy: env, algo, seed, timesteps, return.
    """
    import pandas as pd

    notes, frames = [], []
    if curves is None or not len(curves):
        return pd.DataFrame(columns=["env", "algo", "seed", "timesteps", "return"]), notes
    per_eval = curves.groupby(["env", "algo", "seed", "timesteps"], as_index=False)["return"].mean()
    for (env, algo), g in per_eval.groupby(["env", "algo"], sort=True):
        seeds = {s: d.sort_values("timesteps") for s, d in g.groupby("seed")}
        start = max(d["timesteps"].iloc[0] for d in seeds.values())
        end = min(d["timesteps"].iloc[-1] for d in seeds.values())
        if start > end:
            notes.append(f"{env} / {algo}: the seeds' evaluation spans do not overlap; curve not drawn")
            continue
        grid = np.unique(g["timesteps"].to_numpy())
        grid = grid[(grid >= start) & (grid <= end)]
        if len(grid) > max_points:
            grid = grid[np.unique(np.linspace(0, len(grid) - 1, max_points).round().astype(int))]
        if end < g["timesteps"].max():
            notes.append(f"{env} / {algo}: curve stops at {int(end)} steps, the last step every seed reached")
        for s, d in seeds.items():
            frames.append(pd.DataFrame(dict(env=env, algo=algo, seed=s, timesteps=grid,
                                            **{"return": np.interp(grid, d["timesteps"], d["return"])})))
    aligned = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["env", "algo", "seed", "timesteps", "return"])
    return aligned, notes


def curve_intervals(aligned, stat: str = "iqm", reps: int = 2000, seed: int = 0):
    """Across-seed ``stat`` (``iqm`` or ``mean``) at each grid step with a 95 %
    bootstrap band (rliable's interval estimates, resampling seeds, the same
    resample at every step of a curve).  One seed: no band (NaN bounds).

    Tidy: env, algo, timesteps, estimate, lower, upper, n_seeds, stat, reps.
    """
    import pandas as pd

    if stat not in ("iqm", "mean"):
        raise ValueError(f"stat must be 'iqm' or 'mean', not {stat!r}")
    func = (lambda s: M.iqm(s[:, 0, :], axis=0)) if stat == "iqm" else (lambda s: s[:, 0, :].mean(axis=0))
    cols = ["env", "algo", "timesteps", "estimate", "lower", "upper", "n_seeds", "stat", "reps"]
    frames = []
    for (env, algo), g in aligned.groupby(["env", "algo"], sort=True):
        wide = g.pivot(index="seed", columns="timesteps", values="return")
        arr = wide.to_numpy(dtype=float)[:, None, :]  # (seeds, 1 task, steps)
        if arr.shape[0] > 1:
            point, ci = _interval(arr, func, reps, seed)
            lo, hi = ci[0], ci[1]
        else:
            point, lo, hi = func(arr), np.full(arr.shape[2], np.nan), np.full(arr.shape[2], np.nan)
        frames.append(pd.DataFrame(dict(env=env, algo=algo, timesteps=wide.columns.to_numpy(), estimate=point,
                                        lower=lo, upper=hi, n_seeds=arr.shape[0], stat=stat, reps=reps)))
    return pd.concat(frames, ignore_index=True)[cols] if frames else pd.DataFrame(columns=cols)


# --------------------------------------------------------------------------- episodes
def success_by_parameter(episodes, param: str, max_levels: int = 20, bins: int = 10):
    """Success rate against a task parameter, episodes pooled over seeds, with 95 % Wilson intervals.

    Per environment: at most ``max_levels`` distinct values of ``param`` are used as
    they are (a sweep); more (a continuously sampled parameter) are cut into ``bins``
    equal-width bins, ``value`` being the bin centre.  Tidy: env, algo, param, value,
    bin_lower, bin_upper, episodes, successes, rate, lower, upper, n_seeds.
    """
    import pandas as pd

    cols = ["env", "algo", "param", "value", "bin_lower", "bin_upper", "episodes", "successes",
            "rate", "lower", "upper", "n_seeds"]
    df = episodes.dropna(subset=[param, "is_success"])
    frames = []
    for env, g in df.groupby("env", sort=True):
        g = g.copy()
        values = np.sort(g[param].unique())
        if len(values) <= max_levels:
            g["_v"], g["_lo"], g["_hi"] = g[param], g[param], g[param]
        else:
            edges = np.linspace(values[0], values[-1], bins + 1)
            idx = np.clip(np.searchsorted(edges, g[param], side="right") - 1, 0, bins - 1)
            g["_v"] = (edges[idx] + edges[idx + 1]) / 2
            g["_lo"], g["_hi"] = edges[idx], edges[idx + 1]
        r = g.groupby(["algo", "_v", "_lo", "_hi"], as_index=False).agg(
            episodes=("is_success", "size"), successes=("is_success", "sum"), n_seeds=("seed", "nunique"))
        r["rate"] = r["successes"] / r["episodes"]
        r["lower"], r["upper"] = M.wilson_interval(r["successes"], r["episodes"])
        r = r.rename(columns={"_v": "value", "_lo": "bin_lower", "_hi": "bin_upper"})
        r.insert(0, "env", env)
        r.insert(2, "param", param)
        frames.append(r[cols])
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=cols)


def success_overall(episodes):
    """Success rate per (env, algo), episodes pooled over seeds, with 95 % Wilson intervals."""
    import pandas as pd

    cols = ["env", "algo", "n_seeds", "episodes", "successes", "rate", "lower", "upper"]
    df = episodes.dropna(subset=["is_success"]) if "is_success" in episodes else episodes.iloc[0:0]
    if not len(df):
        return pd.DataFrame(columns=cols)
    r = df.groupby(["env", "algo"], as_index=False).agg(
        n_seeds=("seed", "nunique"), episodes=("is_success", "size"), successes=("is_success", "sum"))
    r["rate"] = r["successes"] / r["episodes"]
    r["lower"], r["upper"] = M.wilson_interval(r["successes"], r["episodes"])
    return r[cols]


def score_summary(scores):
    """Per (env, algo) summary of per-run scores: n_seeds, mean, std (ddof=1, across seeds), IQM,
    min, max, and the normalised mean when a reference exists.  Tidy."""
    import pandas as pd

    rows = []
    for (env, algo), g in scores.groupby(["env", "algo"], sort=True):
        s = g["score"].to_numpy(dtype=float)
        row = dict(env=env, algo=algo, n_seeds=len(s), mean=s.mean(),
                   **{STD_COL: s.std(ddof=STD_DDOF) if len(s) > 1 else np.nan},
                   iqm=float(M.iqm(s)), min=s.min(), max=s.max())
        for col in ("mean_length", "mean_distance"):
            if col in g:
                row[col] = g[col].mean()
        row["source"] = ", ".join(sorted(set(g["source"].str.replace(r" \(\d+ steps\)", "", regex=True))))
        if "normalised" in g:
            row["normalised_mean"] = g["normalised"].mean()
        rows.append(row)
    return pd.DataFrame(rows)


def episode_summary(episodes):
    """Per (env, algo) over test episodes: n_seeds, episodes, mean return, std (ddof=1) of the
    per-seed means, IQM of the per-seed means, mean length, mean forward distance (NaN when the
    env exposes no forward position)."""
    import pandas as pd

    rows = []
    for (env, algo), g in episodes.groupby(["env", "algo"], sort=True):
        per_seed = g.groupby("seed")["return"].mean().to_numpy(dtype=float)
        rows.append({"env": env, "algo": algo, "n_seeds": len(per_seed), "episodes": len(g),
                     "mean_return": g["return"].mean(),
                     SEED_STD_COL: per_seed.std(ddof=STD_DDOF) if len(per_seed) > 1 else np.nan,
                     "iqm_of_seed_means": float(M.iqm(per_seed)),
                     "mean_length": g["length"].mean() if "length" in g else np.nan,
                     "mean_distance": (pd.to_numeric(g["distance"], errors="coerce").mean()
                                       if "distance" in g else np.nan)})
    return pd.DataFrame(rows)
