"""Study reports: trials table, best file, figures and paper 001's tables.

Three layers, as elsewhere in the suite: tidy tables from a study
(:func:`trials_frame`), plots that take and return an Axes, and
:func:`write_study_report` / :func:`write_env_tables`, the only functions
that write files.  A study's report writes only its own folder; the per-env
Tables 1 and 2 are written only by ``bench tune --tables`` (from every study
of that env in one storage, listed in ``sources.csv`` and under each table).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bench.io import atomic_path, atomic_write_csv, atomic_write_text
from bench.tune.final import FINAL_ATTR, describe_final
from bench.tune.study import best_trial

# Paper 001's Table 1 rows first, then anything else any study tuned.
TABLE1_ROWS = [("learning_rate", "Learning rate (η)"), ("gamma", "Discount factor (γ)"),
               ("gae_lambda", "GAE parameter (λ)"), ("ent_coef", "Entropy coef. (β)"),
               ("tau", "Polyak update (τ)")]


# ------------------------------------------------------------------------ tables
def trials_frame(study):
    """One row per trial: number, state, value, params..., reasons, run folder."""
    import pandas as pd

    rows = []
    for t in study.get_trials(deepcopy=False):
        last = max(t.intermediate_values) if t.intermediate_values else None
        row = {"number": t.number, "state": t.state.name, "value": t.value,
               "last_step": last, "last_intermediate": t.intermediate_values.get(last) if last is not None else None,
               "duration_s": t.duration.total_seconds() if t.duration else None}
        row.update({f"params_{k}": v for k, v in t.params.items()})
        row["reason"] = t.user_attrs.get("prune_reason") or t.user_attrs.get("fail_reason")
        row["run_dir"] = t.user_attrs.get("run_dir")
        row["retried_from"] = t.user_attrs.get("retried_from", t.system_attrs.get("failed_trial"))
        rows.append(row)
    return pd.DataFrame(rows)


def best_file_data(study, trial=None) -> dict[str, Any]:
    """What best.yaml holds: metadata and ``hyperparams`` (preset layers + the trial's values)."""
    from bench.config import algo_schema, resolve_hyperparams

    trial = trial or best_trial(study)
    a = study.user_attrs
    hp = resolve_hyperparams(a["algo"], a["env"], a.get("preset", "tuned"), None, trial.user_attrs["hyperparams"])
    schema = algo_schema(a["algo"])
    keep = {k: v for k, v in hp.items() if v != schema[k][1] or k in trial.user_attrs["hyperparams"]}
    return {
        "study": study.study_name, "algo": a["algo"], "env": a["env"], "trial": trial.number,
        "value": float(trial.value), "objective": a.get("objective"), "timesteps": a.get("timesteps"),
        "seeds": a.get("seeds"), "preset": a.get("preset"), "backend": a.get("backend") or "sb3",
        "suite_version": a.get("suite_version"),
        "tuned": sorted(trial.params), "hyperparams": keep,
    }


def command_path(path: Path) -> str:
    """``path`` as a reader of the committed file would type it: relative to the root of the
    git work tree holding it (``.git`` is a folder in a clone, a file in a worktree), else as given."""
    full = Path(path).resolve()
    for root in full.parents:
        if (root / ".git").exists():
            return full.relative_to(root).as_posix()
    return str(path)


def write_best_file(study, path: Path) -> Path | None:
    if best_trial(study) is None:
        return None
    data = best_file_data(study)
    head = (f"# Best trial of Optuna study '{data['study']}' (bench tune). Train it with:\n"
            f"#   bench train --algo {data['algo']} --env {data['env']} --hyperparams {command_path(path)}"
            + (f" --backend {data['backend']}" if data["backend"] != "sb3" else "") + "\n"
            f"# 'hyperparams' = preset '{data['preset']}' + the trial's fixed and sampled values.\n")
    atomic_write_text(path, head + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    return path


def fmt(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if v != 0 and (abs(v) < 1e-2 or abs(v) >= 1e5):
        return f"{v:.2e}"
    return f"{v:.5g}"


def table1(studies: dict[str, Any]):
    """Paper 001 Table 1: rows = hyperparameters, one column per algorithm (best trial's values)."""
    import pandas as pd

    cols: dict[str, dict[str, Any]] = {}
    extra: list[str] = []
    for algo, study in studies.items():
        t = best_trial(study)
        if t is None:
            continue
        hp = t.user_attrs.get("hyperparams") or t.params
        col = {k: hp.get(k) for k in t.params}
        col["best objective"] = t.value
        col["trials (complete/pruned/failed)"] = "{COMPLETE}/{PRUNED}/{FAIL}".format(**_counts(study))
        cols[algo.upper()] = col
        extra += [k for k in t.params if k not in dict(TABLE1_ROWS) and k not in extra]
    names = dict(TABLE1_ROWS)
    index = [k for k, _ in TABLE1_ROWS] + sorted(extra) + ["best objective", "trials (complete/pruned/failed)"]
    df = pd.DataFrame({a: [c.get(k) for k in index] for a, c in cols.items()},
                      index=[names.get(k, k) for k in index])
    df.index.name = "Hyperparameter"
    return df


def _counts(study) -> dict[str, int]:
    from bench.tune.study import counts

    return counts(study)


def to_markdown(df, floatfmt=fmt) -> str:
    head = [df.index.name or ""] + [str(c) for c in df.columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for idx, row in df.iterrows():
        lines.append("| " + " | ".join([str(idx)] + [floatfmt(v) for v in row]) + " |")
    return "\n".join(lines) + "\n"


def to_latex(df, caption: str, floatfmt=fmt) -> str:
    def esc(s: str) -> str:
        for a, b in [("\\", r"\textbackslash{}"), ("_", r"\_"), ("%", r"\%"), ("&", r"\&"), ("#", r"\#"),
                     ("η", r"$\eta$"), ("γ", r"$\gamma$"), ("λ", r"$\lambda$"), ("β", r"$\beta$"),
                     ("τ", r"$\tau$")]:
            s = s.replace(a, b)
        return s

    cols = "l" + "r" * len(df.columns)
    lines = [r"\begin{table}[t]", r"\centering", f"\\caption{{{esc(caption)}}}", f"\\begin{{tabular}}{{{cols}}}",
             r"\hline", " & ".join([esc(df.index.name or "")] + [esc(str(c)) for c in df.columns]) + r" \\",
             r"\hline"]
    for idx, row in df.iterrows():
        lines.append(" & ".join([esc(str(idx))] + [esc(floatfmt(v)) for v in row]) + r" \\")
    lines += [r"\hline", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def write_table(df, stem: Path, caption: str) -> list[Path]:
    stem.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_csv(stem.with_suffix(".csv"), df.reset_index())
    atomic_write_text(stem.with_suffix(".md"), f"{caption}\n\n" + to_markdown(df))
    atomic_write_text(stem.with_suffix(".tex"), to_latex(df, caption))
    return [stem.with_suffix(s) for s in (".csv", ".md", ".tex")]


# ------------------------------------------------------------------------- plots
def plot_history(df, ax=None, title: str = "optimisation history"):
    """Objective of each trial (pruned: last intermediate value, marked x) and the best so far."""
    from bench.report.style import new_figure, place_legend, suite_style

    ax = ax if ax is not None else new_figure()[1]
    done = df[df["state"] == "COMPLETE"].sort_values("number")
    pruned = df[df["state"] == "PRUNED"]
    with suite_style():
        ax.scatter(done["number"], done["value"], s=18, label="complete")
        if len(pruned):
            ax.scatter(pruned["number"], pruned["last_intermediate"], marker="x", s=18, color="grey",
                       label="pruned (last intermediate)")
        if len(done):
            ax.step(done["number"], done["value"].cummax(), where="post", color="C3", label="best so far")
        ax.set_xlabel("trial")
        ax.set_ylabel("objective (mean of the last evaluations)")
        ax.set_title(title)
        place_legend(ax)
    return ax


def plot_contour(study, x: str = "learning_rate", y: str = "gamma", ax=None):
    """Paper 001 Figures 2-5: objective over (x, y), Optuna's contour (log axes where sampled so)."""
    import optuna

    from optuna.trial import TrialState

    from bench.report.style import figsize_px, new_figure, suite_style

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    n_all = len(study.get_trials(deepcopy=False))
    if len(done) >= 2 and all(x in t.params and y in t.params for t in done):
        import warnings

        with warnings.catch_warnings(), suite_style():
            warnings.simplefilter("ignore")
            ax = optuna.visualization.matplotlib.plot_contour(study, params=[x, y])
            ax.get_figure().set_size_inches(*figsize_px())
            # Optuna's contour interpolates complete trials only: say how many of all it shows
            ax.set_title(f"{study.study_name}: objective over {x} x {y}\n"
                         f"({len(done)} complete trials of {n_all}; pruned and failed trials not shown)")
        return ax
    ax = ax if ax is not None else new_figure()[1]
    ax.text(0.5, 0.5, f"need >= 2 complete trials with {x} and {y}", ha="center", transform=ax.transAxes)
    return ax


def importances(study) -> tuple[dict[str, float], str]:
    """Hyperparameter importances and the evaluator's name; ({}, name) when too few trials.

    fANOVA (Optuna's default, fixed seed) when scikit-learn is installed, else
    PED-ANOVA (Optuna's, no extra dependency)."""
    import optuna

    try:
        import sklearn  # noqa: F401

        evaluator, name = optuna.importance.FanovaImportanceEvaluator(seed=0), "fANOVA"
    except ImportError:
        evaluator, name = optuna.importance.PedAnovaImportanceEvaluator(), "PED-ANOVA"
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return dict(optuna.importance.get_param_importances(study, evaluator=evaluator)), name
    except (RuntimeError, ValueError, ZeroDivisionError):
        return {}, name


def plot_importances(imp: dict[str, float], ax=None, evaluator: str = "fANOVA"):
    from bench.report.style import new_figure, suite_style

    ax = ax if ax is not None else new_figure()[1]
    names = list(imp)[::-1]
    with suite_style():
        ax.barh(names, [imp[n] for n in names])
        ax.set_xlabel(f"importance ({evaluator}, complete trials)")
        ax.set_title("hyperparameter importances")
        if not imp:
            ax.text(0.5, 0.5, "too few complete trials", ha="center", transform=ax.transAxes)
    return ax


def _save(ax, path: Path) -> Path:
    import matplotlib.pyplot as plt

    from bench.report.style import save_figure

    fig = ax.get_figure()
    with atomic_path(path, suffix=".png") as tmp:
        Path(tmp).write_bytes(save_figure(fig, "png"))
    plt.close(fig)
    return path


# --------------------------------------------------------------------- the writers
def write_study_report(study, folder: Path) -> list[Path]:
    """trials.csv, best.yaml, history.png, contour_lr_gamma.png, importances.{png,csv}, summary.md."""
    import matplotlib

    matplotlib.use("Agg")
    import pandas as pd

    folder.mkdir(parents=True, exist_ok=True)
    df = trials_frame(study)
    written = []
    atomic_write_csv(folder / "trials.csv", df)
    written.append(folder / "trials.csv")
    best = write_best_file(study, folder / "best.yaml")
    if best:
        written.append(best)
    written.append(_save(plot_history(df, title=f"{study.study_name}: optimisation history"), folder / "history.png"))
    params = set().union(*[set(t.params) for t in study.get_trials(deepcopy=False)]) if len(df) else set()
    y = "gamma" if "gamma" in params else next(iter(sorted(params - {"learning_rate"})), "gamma")
    written.append(_save(plot_contour(study, "learning_rate", y), folder / f"contour_learning_rate_{y}.png"))
    imp, evaluator = importances(study)
    atomic_write_csv(folder / "importances.csv", pd.DataFrame({"param": list(imp), "importance": list(imp.values()),
                                                               "evaluator": evaluator}))
    written += [folder / "importances.csv", _save(plot_importances(imp, evaluator=evaluator), folder / "importances.png")]
    written.append(_write_summary(study, df, imp, folder / "summary.md", evaluator))
    return written


def _write_summary(study, df, imp, path: Path, evaluator: str = "fANOVA") -> Path:
    a = study.user_attrs
    c = _counts(study)
    t = best_trial(study)
    lines = [f"# Study {study.study_name}", "",
             f"- algo {a.get('algo')}, env {a.get('env')}, {a.get('timesteps')} steps per trial, "
             f"seeds {a.get('seeds')}, preset {a.get('preset')}, backend {a.get('backend') or 'sb3'}",
             f"- objective: {a.get('objective')}",
             f"- trials: {c['COMPLETE']} complete, {c['PRUNED']} pruned, {c['FAIL']} failed, "
             f"{c['RUNNING']} running",
             f"- wall time of trials: {df['duration_s'].sum():.0f} s (sum over trials)" if len(df) else "- no trials"]
    if t is not None:
        lines.append(f"- best: trial {t.number}, objective {t.value:.4g}")
        final = a.get(FINAL_ATTR)
        if final:
            lines.append(f"- final test: {describe_final(t.value, final)}")
        lines += ["", "| param | value |", "|---|---|"]
        lines += [f"| {k} | {fmt(v)} |" for k, v in t.params.items()]
    if imp:
        lines += ["", f"Importances ({evaluator}): " + ", ".join(f"{k} {v:.2f}" for k, v in imp.items())]
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def test_table(studies: dict[str, Any]):
    """Paper 001's Table 2 on several seeds: one row per fresh retrained seed (its mean test return),
    then their mean and sample std (ddof=1), and the best trial's tuning objective beside them."""
    import pandas as pd

    finals = {a: st.user_attrs[FINAL_ATTR] for a, st in studies.items() if st.user_attrs.get(FINAL_ATTR)}
    if not finals:
        return None
    n = max(len(f["seed_means"]) for f in finals.values())
    cols = {}
    for algo, f in finals.items():
        best = best_trial(studies[algo])
        means = list(f["seed_means"]) + [np.nan] * (n - len(f["seed_means"]))
        cols[algo.upper()] = means + [f["mean"], f["std"] if f["std"] is not None else np.nan,
                                      best.value if best is not None else np.nan]
    seeds = {tuple(f["seeds"]) for f in finals.values()}
    episodes = {f["episodes"] for f in finals.values()}
    of = f"its {episodes.pop()} test episodes" if len(episodes) == 1 else "its test episodes"
    # rows named by the retrained seed when every study used the same fresh seeds, else by position
    rows = ([f"Seed {s} (mean of {of})" for s in seeds.pop()] if len(seeds) == 1 else
            [f"Retrained run {i + 1} (mean of {of})" for i in range(n)])
    index = rows + ["Mean over seeds", "Std over seeds (ddof=1)", "Best tuning objective (best of N: optimistic)"]
    df = pd.DataFrame(cols, index=index)
    df.index.name = "Test"
    return df


def pick_studies(studies: list) -> dict[str, Any]:
    """One study per algorithm: the one with the most trials (ties: the later name)."""
    per_algo: dict[str, Any] = {}
    for study in sorted(studies, key=lambda st: (len(st.get_trials(deepcopy=False)), st.study_name)):
        per_algo[study.user_attrs["algo"]] = study
    return per_algo


def sources_frame(studies: list, per_algo: dict[str, Any], storage: str):
    """Every study of the env in the storage, and whether (and as which column) the tables use it."""
    import pandas as pd

    rows = []
    used = {st.study_name for st in per_algo.values()}
    for st in sorted(studies, key=lambda st: st.study_name):
        c = _counts(st)
        best = best_trial(st)
        rows.append({"algo": st.user_attrs.get("algo"), "study": st.study_name, "used": st.study_name in used,
                     "storage": storage, "timesteps": st.user_attrs.get("timesteps"),
                     "seeds": st.user_attrs.get("seeds"), "complete": c["COMPLETE"], "pruned": c["PRUNED"],
                     "failed": c["FAIL"], "best_trial": best.number if best is not None else None,
                     "final_test_seeds": (st.user_attrs.get(FINAL_ATTR) or {}).get("seeds")})
    return pd.DataFrame(rows)


def write_env_tables(studies: list, env: str, folder: Path, storage: str) -> list[Path]:
    """Tables 1 (and 2 where final tests exist) of ``env`` from ``studies``, with their sources."""
    per_algo = pick_studies(studies)
    src = sources_frame(studies, per_algo, storage)
    note = "Sources: " + "; ".join(f"{r.algo}: study '{r.study}' ({r.complete} complete, {r.pruned} pruned)"
                                   for r in src.itertuples() if r.used) + f" in {storage}"
    unused = [r.study for r in src.itertuples() if not r.used]
    note += f" (not used: {', '.join(unused)}, fewer trials)." if unused else "."
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_csv(folder / "sources.csv", src)
    written = [folder / "sources.csv"]
    written += write_table(table1(per_algo), folder / "table1_hyperparams",
                           f"Optimal hyperparameters found by TPE on {env} (best trial per algorithm). {note}")
    t2 = test_table(per_algo)
    if t2 is not None:
        written += write_table(t2, folder / "table2_test_rewards",
                               f"Test returns of the best configurations on {env}, retrained on fresh seeds. "
                               f"{note}")
    return written
