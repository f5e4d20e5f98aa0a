"""Plot functions: tidy DataFrame (and optionally an Axes) in, matplotlib Figure out.

Figures are built with ``matplotlib.figure.Figure`` directly, not pyplot: no
global figure state, no GUI backend, nothing to ``show`` or close.  Saving is the
caller's job (``fig.savefig(path)``).  Every function accepts ``ax=`` to draw into
an existing Axes (the Figure returned is then ``ax.figure``) except the
multi-panel ones, which accept ``fig=``.  ``colors`` ({algo: colour}, see
:func:`algo_colors`) keeps an algorithm's colour the same across figures.
"""

from __future__ import annotations

import math

import numpy as np

_METRIC_TITLES = {"median": "Median", "iqm": "IQM", "mean": "Mean", "optimality_gap": "Optimality gap"}


def algo_colors(algos) -> dict:
    """One colour per algorithm, stable across figures (tab10 in sorted order)."""
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return {a: cmap(i % 10) for i, a in enumerate(sorted(set(algos)))}


def _new_axes(ax=None, figsize=(6, 4)):
    from matplotlib.figure import Figure

    if ax is not None:
        return ax.figure, ax
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots()


def _grid(n: int, ncols: int, panel=(4.2, 3.2), fig=None):
    from matplotlib.figure import Figure

    ncols = max(1, min(ncols, n))
    nrows = math.ceil(n / ncols)
    fig = fig or Figure(figsize=(panel[0] * ncols, panel[1] * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False).ravel())
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def _style(ax):
    ax.spines["top"].set_visible(False)
    ax.spines["right"].set_visible(False)
    ax.grid(True, alpha=0.25)


def plot_learning_curve(curves, ax=None, colors=None, title=None):
    """One environment: estimate against timesteps, one line per algorithm, band = [lower, upper].

    ``curves``: tidy rows of :func:`bench.report.stats.curve_intervals` for ONE env.
    """
    fig, ax = _new_axes(ax)
    colors = colors or algo_colors(curves["algo"])
    for algo, g in curves.groupby("algo", sort=True):
        g = g.sort_values("timesteps")
        n = int(g["n_seeds"].iloc[0]) if "n_seeds" in g else None
        ax.plot(g["timesteps"], g["estimate"], color=colors[algo], lw=1.8,
                label=f"{algo} ({n} seed{'s' if n != 1 else ''})" if n else algo)
        if g["lower"].notna().any():
            ax.fill_between(g["timesteps"], g["lower"], g["upper"], color=colors[algo], alpha=0.2, lw=0)
    stat = str(curves["stat"].iloc[0]).upper() if "stat" in curves and len(curves) else "IQM"
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"evaluation return ({stat} over seeds)")
    if title or (len(curves) and "env" in curves):
        ax.set_title(title or str(curves["env"].iloc[0]))
    ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))
    _style(ax)
    ax.legend(fontsize="small", frameon=False)
    return fig


def _env_panels(df, plot_one, ncols: int, fig, colors):
    """One panel per environment, drawn by ``plot_one(df_env, ax=, colors=, title=)``."""
    envs = sorted(df["env"].unique())
    fig, axes = _grid(max(1, len(envs)), ncols, fig=fig)
    colors = colors or algo_colors(df["algo"])
    for ax, env in zip(axes, envs):
        plot_one(df[df["env"] == env], ax=ax, colors=colors, title=env)
    return fig


def plot_learning_curves(curves, ncols: int = 3, fig=None, colors=None):
    """All environments, one panel each (seed 002's Figure 3), shared algorithm colours."""
    fig = _env_panels(curves, plot_learning_curve, ncols, fig, colors)
    if len(curves):
        stat = str(curves["stat"].iloc[0]).upper()
        fig.suptitle(f"Learning curves ({stat} over seeds, 95% band)", fontsize="medium")
    return fig


def plot_aggregate_metrics(aggregates, metrics=("median", "iqm", "mean", "optimality_gap"), fig=None,
                           colors=None):
    """One panel per metric: point estimate and 95 % interval per algorithm (normalised score)."""
    from matplotlib.figure import Figure

    algos = list(dict.fromkeys(aggregates["algo"]))
    colors = colors or algo_colors(algos)
    fig = fig or Figure(figsize=(3.2 * len(metrics), 0.45 * len(algos) + 1.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(metrics), sharey=True, squeeze=False).ravel())
    for ax, metric in zip(axes, metrics):
        g = aggregates[aggregates["metric"] == metric].set_index("algo").reindex(algos)
        y = np.arange(len(algos))
        for i, a in enumerate(algos):
            ax.barh(i, g.loc[a, "upper"] - g.loc[a, "lower"], left=g.loc[a, "lower"], height=0.6,
                    color=colors[a], alpha=0.75)
            ax.vlines(g.loc[a, "estimate"], i - 0.3, i + 0.3, color="k", lw=1.5)
        ax.set_yticks(y, algos)
        ax.set_title(_METRIC_TITLES.get(metric, metric))
        ax.set_xlabel("normalised score")
        _style(ax)
    axes[0].invert_yaxis()
    return fig


def plot_performance_profiles(profiles, ax=None, colors=None):
    """Fraction of runs with normalised score > tau, per algorithm, 95 % band."""
    fig, ax = _new_axes(ax)
    colors = colors or algo_colors(profiles["algo"])
    for algo, g in profiles.groupby("algo", sort=True):
        g = g.sort_values("tau")
        ax.plot(g["tau"], g["fraction"], color=colors[algo], lw=1.8, label=algo)
        ax.fill_between(g["tau"], g["lower"], g["upper"], color=colors[algo], alpha=0.2, lw=0)
    ax.set_xlabel(r"normalised score $\tau$")
    ax.set_ylabel(r"fraction of runs with score $> \tau$")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("Performance profiles (score distributions)")
    _style(ax)
    ax.legend(fontsize="small", frameon=False)
    return fig


def plot_probability_of_improvement(poi, ax=None, colors=None):
    """P(X > Y) with 95 % interval, one row per pair; the 0.5 line marks no difference."""
    fig, ax = _new_axes(ax, figsize=(6, 0.4 * max(1, len(poi)) + 1.2))
    colors = colors or algo_colors(list(poi["algo_x"]) + list(poi["algo_y"]))
    labels = [f"P({x} > {y})" for x, y in zip(poi["algo_x"], poi["algo_y"])]
    for i, row in enumerate(poi.itertuples()):
        ax.barh(i, row.upper - row.lower, left=row.lower, height=0.6, color=colors[row.algo_x], alpha=0.75)
        ax.vlines(row.estimate, i - 0.3, i + 0.3, color="k", lw=1.5)
        ax.plot([row.estimate], [i], "o", color=colors[row.algo_x], mec="k", ms=5)  # visible at 0-width
    ax.axvline(0.5, color="grey", ls="--", lw=1)
    ax.set_yticks(np.arange(len(poi)), labels)
    ax.invert_yaxis()
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel("probability of improvement")
    _style(ax)
    return fig


def plot_success_by_parameter(success, ax=None, colors=None, title=None):
    """One environment: success rate against the task parameter, one line per algorithm,
    95 % Wilson intervals as error bars (seed 000's Figure 3)."""
    fig, ax = _new_axes(ax)
    colors = colors or algo_colors(success["algo"])
    for algo, g in success.groupby("algo", sort=True):
        g = g.sort_values("value")
        # Wilson intervals contain the rate; clip float round-off at rates of 0 and 1
        err = np.clip(np.vstack([g["rate"] - g["lower"], g["upper"] - g["rate"]]).astype(float), 0, None)
        ax.errorbar(g["value"], g["rate"], yerr=err, color=colors[algo], marker="o", ms=4, capsize=3,
                    lw=1.6, label=algo)
    param = str(success["param"].iloc[0]) if len(success) else "parameter"
    ax.set_xlabel(param)
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.03, 1.03)
    if title or (len(success) and "env" in success):
        ax.set_title(title or str(success["env"].iloc[0]))
    _style(ax)
    ax.legend(fontsize="small", frameon=False)
    return fig


def plot_success_by_parameters(success, ncols: int = 3, fig=None, colors=None):
    """Every environment that has the parameter, one panel each, shared colours."""
    fig = _env_panels(success, plot_success_by_parameter, ncols, fig, colors)
    if len(success):
        fig.suptitle(f"Success by {success['param'].iloc[0]} (95% Wilson)", fontsize="medium")
    return fig
