"""Summaries of raw values: success rates (overall and by task parameter, Wilson intervals) and the
per-(env, algo) tables of run scores and test episodes. Tidy DataFrames in and out; no bootstrap."""

from __future__ import annotations

import numpy as np

from bench.report import metrics as M
from bench.tables import SEED_STD_COL, STD_COL, STD_DDOF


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
