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

from bench.report.stats import SMALL_N
from bench.report.style import DPI, figsize_px, new_figure, place_legend, styled

_METRIC_TITLES = {"median": "Median", "iqm": "IQM", "mean": "Mean", "optimality_gap": "Optimality gap"}


def algo_colors(algos) -> dict:
    """One colour per algorithm, stable across figures (tab10 in sorted order)."""
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return {a: cmap(i % 10) for i, a in enumerate(sorted(set(algos)))}


def _new_axes(ax=None, height_px=None):
    if ax is not None:
        return ax.figure, ax
    return new_figure(height_px=height_px)


def _grid(n: int, ncols: int, panel=(560, 420), fig=None):
    """Panels of ``panel`` pixels (the suite style; at least 800 px wide in all)."""
    from matplotlib.figure import Figure

    ncols = max(1, min(ncols, n))
    nrows = math.ceil(n / ncols)
    fig = fig or Figure(figsize=figsize_px(panel[0] * ncols + 160, panel[1] * nrows), dpi=DPI,
                        layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False).ravel())
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def _style(ax):
    ax.spines["top"].set_visible(False)
    ax.spines["right"].set_visible(False)
    ax.grid(True, alpha=0.25)


def _n_label(algo, n) -> str:
    if not n:
        return algo
    warn = f", < {SMALL_N}: band unreliable" if 1 < n < SMALL_N else ""
    return f"{algo} ({n} seed{'s' if n != 1 else ''}{warn})"


#: an evaluation closer than this fraction of the usual evaluation interval to the previous one is
#: not drawn (see :func:`drop_close_evaluations`)
CLOSE_EVAL_FRACTION = 0.2


def drop_close_evaluations(g, fraction: float = CLOSE_EVAL_FRACTION):
    """Rows of one curve (sorted by ``timesteps``) without the points that lie within ``fraction``
    of the median evaluation interval of the previous kept point.

    A run extended with ``--resume`` is evaluated at its old budget and again at the first
    evaluation of the extension (1 000 000 and 1 003 520 with a 50 000 interval): drawn, the two
    make a near-vertical hook that is evaluation noise, not learning. The earlier point is kept;
    at the end of a curve the last point is kept instead (it is the final evaluation)."""
    t = g["timesteps"].to_numpy(dtype=float)
    if len(t) < 3:
        return g
    interval = float(np.median(np.diff(t)))
    keep = [0]
    for i in range(1, len(t)):
        if t[i] - t[keep[-1]] >= fraction * interval:
            keep.append(i)
        elif i == len(t) - 1 and len(keep) > 1:
            keep[-1] = i
    return g.iloc[keep]


@styled
def plot_learning_curve(curves, ax=None, colors=None, title=None, legend=True, ylabel=None):
    """One environment: estimate against timesteps, one line per algorithm, band = [lower, upper].

    ``curves``: tidy rows of :func:`bench.report.stats.curve_intervals` (or
    :func:`~bench.report.stats.success_curves`, with its ``ylabel``) for ONE env.
    """
    fig, ax = _new_axes(ax)
    colors = colors or algo_colors(curves["algo"])
    for algo, g in curves.groupby("algo", sort=True):
        g = drop_close_evaluations(g.sort_values("timesteps"))
        n = int(g["n_seeds"].iloc[0]) if "n_seeds" in g else None
        ax.plot(g["timesteps"], g["estimate"], color=colors[algo], lw=1.8, label=_n_label(algo, n))
        if g["lower"].notna().any():
            ax.fill_between(g["timesteps"], g["lower"], g["upper"], color=colors[algo], alpha=0.2, lw=0)
    stat = str(curves["stat"].iloc[0]).upper() if "stat" in curves and len(curves) else "IQM"
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel or f"evaluation return ({stat} over seeds)")
    if title or (len(curves) and "env" in curves):
        ax.set_title(title or str(curves["env"].iloc[0]))
    ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))
    _style(ax)
    if legend:
        place_legend(ax)
    return fig


def _env_panels(df, plot_one, ncols: int, fig, colors):
    """One panel per environment, drawn by ``plot_one(df_env, ax=, colors=, title=)``."""
    envs = sorted(df["env"].unique())
    fig, axes = _grid(max(1, len(envs)), ncols, fig=fig)
    colors = colors or algo_colors(df["algo"])
    for ax, env in zip(axes, envs):
        plot_one(df[df["env"] == env], ax=ax, colors=colors, title=env, legend=False)
    # one legend for every panel, outside them on the right (centred: never under the figure title)
    handles = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside right center", frameon=False)
    return fig


@styled
def plot_learning_curves(curves, ncols: int = 3, fig=None, colors=None):
    """All environments, one panel each (paper 002's Figure 3), shared algorithm colours,
    one legend outside the panels."""
    fig = _env_panels(curves, plot_learning_curve, ncols, fig, colors)
    if len(curves):
        stat = str(curves["stat"].iloc[0]).upper()
        fig.suptitle(f"Learning curves ({stat} over seeds, 95% band)", fontsize="medium")
    return fig


@styled
def plot_success_curves(success, ncols: int = 3, fig=None, colors=None):
    """Success rate of the evaluation episodes against env steps, one panel per env (95% Wilson band)."""
    from functools import partial

    one = partial(plot_learning_curve, ylabel="success rate (evaluation episodes)")
    fig = _env_panels(success, one, ncols, fig, colors)
    if len(success):
        fig.suptitle("Success rate during training (evaluation episodes of all seeds pooled, 95% Wilson band)",
                     fontsize="medium")
    return fig


def _small_n_label(ax, row: int, text: str) -> None:
    """The red small-n warning of box ``row`` (boxes 0.6 high, rows 1 apart, y axis top to bottom):
    right-aligned in the gap under the box, so that it never sits on a box or its per-run dots."""
    ax.annotate(text, (1.0, row + 0.3), xycoords=("axes fraction", "data"), xytext=(-2, -1),
                textcoords="offset points", ha="right", va="top", fontsize="x-small", color="firebrick")


@styled
def plot_aggregate_metrics(aggregates, metrics=("median", "iqm", "mean", "optimality_gap"), fig=None,
                           colors=None, points=None):
    """One panel per metric: point estimate and 95 % interval per algorithm (normalised score).

    ``points`` ({algo: (runs, tasks) normalised scores}): each run's own value of the metric
    is drawn as a dot (always shown when an algorithm has fewer than :data:`SMALL_N` runs,
    whose interval is then marked ``n < 5``).  Each panel spans at least 0.1 score units and
    has at most 4 ticks, so a tiny interval never crowds its tick labels.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    from bench.report import metrics as M

    algos = list(dict.fromkeys(aggregates["algo"]))
    colors = colors or algo_colors(algos)
    fig = fig or Figure(figsize=figsize_px(max(260 * len(metrics) + 120, 800), 46 * len(algos) + 170), dpi=DPI,
                        layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(metrics), sharey=True, squeeze=False).ravel())
    per_run = {}
    for a, s in (points or {}).items():
        s = np.asarray(s, dtype=float)
        per_run[a] = np.array([M.aggregates(s[i:i + 1]) for i in range(s.shape[0])])  # runs x 4
    for j, (ax, metric) in enumerate(zip(axes, metrics)):
        g = aggregates[aggregates["metric"] == metric].set_index("algo").reindex(algos)
        y = np.arange(len(algos))
        lo_all, hi_all = [], []
        for i, a in enumerate(algos):
            lo, hi, est = g.loc[a, "lower"], g.loc[a, "upper"], g.loc[a, "estimate"]
            ax.barh(i, hi - lo, left=lo, height=0.6, color=colors[a], alpha=0.75)
            ax.vlines(est, i - 0.3, i + 0.3, color="k", lw=1.5)
            lo_all += [lo, est]
            hi_all += [hi, est]
            if a in per_run and metric in M.AGGREGATE_METRICS:
                v = per_run[a][:, M.AGGREGATE_METRICS.index(metric)]
                ax.plot(v, np.full(len(v), i) + np.linspace(-0.15, 0.15, len(v)), "o", ms=3.5, mfc="white",
                        mec="k", mew=0.8, zorder=3, label="per-run value" if i == 0 and j == 0 else None)
                lo_all += list(v)
                hi_all += list(v)
            n = int(g.loc[a, "n_runs"]) if "n_runs" in g else SMALL_N
            if n < SMALL_N:
                _small_n_label(ax, i, f"n={n} < {SMALL_N}")
        lo_v, hi_v = np.nanmin(lo_all), np.nanmax(hi_all)
        mid, half = (lo_v + hi_v) / 2, max((hi_v - lo_v) / 2 * 1.15, 0.05)
        ax.set_xlim(mid - half, mid + half)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=4, min_n_ticks=2))
        ax.set_yticks(y, algos)
        ax.set_title(_METRIC_TITLES.get(metric, metric))
        ax.set_xlabel("normalised score")
        _style(ax)
    axes[0].set_ylim(len(algos) - 0.5 + 0.2, -0.5)  # top to bottom, room under the last box for its label
    return fig


@styled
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
    if len(profiles):
        ax.set_xlim(float(profiles["tau"].min()), float(profiles["tau"].max()))
    ax.set_title("Performance profiles (score distributions)")
    _style(ax)
    place_legend(ax)
    return fig


@styled
def plot_probability_of_improvement(poi, ax=None, colors=None):
    """P(X > Y) with 95 % interval, one row per pair; the 0.5 line marks no difference.
    Pairs where either algorithm has fewer than :data:`SMALL_N` runs are marked ``n < 5``."""
    fig, ax = _new_axes(ax, height_px=40 * max(1, len(poi)) + 150)
    colors = colors or algo_colors(list(poi["algo_x"]) + list(poi["algo_y"]))
    labels = [f"P({x} > {y})" for x, y in zip(poi["algo_x"], poi["algo_y"])]
    for i, row in enumerate(poi.itertuples()):
        ax.barh(i, row.upper - row.lower, left=row.lower, height=0.6, color=colors[row.algo_x], alpha=0.75)
        ax.vlines(row.estimate, i - 0.3, i + 0.3, color="k", lw=1.5)
        ax.plot([row.estimate], [i], "o", color=colors[row.algo_x], mec="k", ms=5)  # visible at 0-width
        n = min(getattr(row, "n_x", SMALL_N), getattr(row, "n_y", SMALL_N))
        if n < SMALL_N:
            _small_n_label(ax, i, f"n={n} < {SMALL_N}: not a reliable interval")
    ax.axvline(0.5, color="grey", ls="--", lw=1)
    ax.set_yticks(np.arange(len(poi)), labels)
    ax.set_ylim(len(poi) - 0.5 + 0.2, -0.5)  # top to bottom, room under the last box for its label
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel("probability of improvement")
    _style(ax)
    return fig


@styled
def plot_success_by_parameter(success, ax=None, colors=None, title=None, legend=True):
    """One environment: success rate against the task parameter, one line per algorithm,
    95 % Wilson intervals as error bars (paper 000's Figure 3)."""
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
    if legend:
        place_legend(ax)
    return fig


@styled
def plot_success_by_parameters(success, ncols: int = 3, fig=None, colors=None):
    """Every environment that has the parameter, one panel each, shared colours."""
    fig = _env_panels(success, plot_success_by_parameter, ncols, fig, colors)
    if len(success):
        fig.suptitle(f"Success by {success['param'].iloc[0]} (95% Wilson)", fontsize="medium")
    return fig
