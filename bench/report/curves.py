"""Learning curves: seeds' curves aligned on common steps, their bootstrap bands over seeds, and the
success rate during training with Wilson intervals. Tidy DataFrames in and out; nothing plots."""

from __future__ import annotations

import numpy as np

from bench.report import metrics as M
from bench.report.bootstrap import interval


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
            point, ci = interval(arr, func, reps, seed)
            lo, hi = ci[0], ci[1]
        else:
            point, lo, hi = func(arr), np.full(arr.shape[2], np.nan), np.full(arr.shape[2], np.nan)
        frames.append(pd.DataFrame(dict(env=env, algo=algo, timesteps=wide.columns.to_numpy(), estimate=point,
                                        lower=lo, upper=hi, n_seeds=arr.shape[0], stat=stat, reps=reps)))
    return pd.concat(frames, ignore_index=True)[cols] if frames else pd.DataFrame(columns=cols)
