"""Curricular vs vanilla: comparison table, objective-over-evaluations curves, picture strip.

Plot functions take data and return a matplotlib Figure; only
:func:`write_comparison` / :func:`write_strip` write files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from bench.paths import shown_path

def comparison_table(out: Path, task: str | None = None):
    """One row per curriculum height: the curricular best at that height, and the vanilla
    run's final best (optimised for the hardest height only) evaluated at that height."""
    import pandas as pd

    from bench.cto.buffer import load_buffer
    from bench.cto.optimize import Evaluator

    cur = load_buffer(Path(out) / "curricular", task=task)
    van = load_buffer(Path(out) / "vanilla", task=cur.task)
    par_p = van.arrays["params"][0]
    from bench.cto.trajectory import Parametrisation

    pd_ = cur.manifest["parametrisation"]
    par = Parametrisation(pd_["horizon_steps"], pd_["knot_steps"])
    from bench.io import read_json

    mc = read_json(Path(out) / "curricular" / "manifest.json")
    mv = read_json(Path(out) / "vanilla" / "manifest.json")
    rows = []
    cum = np.cumsum([s["evaluations"] for s in mc["stages"]])
    hardest = float(cur.heights[-1])
    for k, st in enumerate(cur.manifest["stages"]):
        ev = Evaluator(cur.task, st["height"], st["x"], par, 1, cur.env_id.rsplit("-", 1)[1])
        try:
            f, res = ev(par_p[None])
        finally:
            ev.close()
        is_hard = abs(st["height"] - hardest) < 1e-9
        rows.append({"height": st["height"], "curricular_objective": round(st["objective"], 3),
                     "curricular_success": bool(st["is_success"]),
                     "curricular_stage_evaluations": int(mc["stages"][k]["evaluations"]),
                     "curricular_cumulative_evaluations": int(cum[k]),
                     "vanilla_objective": round(float(f[0]), 3), "vanilla_success": bool(res.is_success[0]),
                     "vanilla_optimised_here": is_hard,
                     "vanilla_evaluations": int(mv["evaluations"]) if is_hard else 0})
    return pd.DataFrame(rows)


def table_markdown(df, task: str, mc: dict, mv: dict) -> str:
    lines = [f"# CTO {task}: curricular vs vanilla CMA-ES (same total evaluations)", "",
             f"Curricular: {mc['evaluations']} evaluations over {len(mc['stages'])} stages, "
             f"{mc['wall_time_s']:.0f} s wall; vanilla (hardest height {df.height.iloc[-1]:.2f} m only, from "
             f"standing): {mv['evaluations']} evaluations, {mv['wall_time_s']:.0f} s wall. Seed {mc['seed']}, "
             f"popsize {mc['settings']['popsize']}. Objective: {mc['objective']} (lower is better).", "",
             "Vanilla columns at heights below the hardest evaluate the vanilla run's final best "
             "(optimised for the hardest height) at that height.", "",
             "| height (m) | curricular objective | curricular success | stage evals | cumulative evals "
             "| vanilla objective | vanilla success |",
             "|---|---|---|---|---|---|---|"]
    for r in df.itertuples():
        mark = " (optimised here)" if r.vanilla_optimised_here else ""
        lines.append(f"| {r.height:.2f} | {r.curricular_objective:.2f} | {'yes' if r.curricular_success else 'no'} "
                     f"| {r.curricular_stage_evaluations} | {r.curricular_cumulative_evaluations} "
                     f"| {r.vanilla_objective:.2f}{mark} | {'yes' if r.vanilla_success else 'no'} |")
    solved = df.height[df.curricular_success]
    lines += ["", f"Curricular: {int(df.curricular_success.sum())}/{len(df)} stages solved, highest height solved "
              f"{solved.max():.2f} m." if len(solved) else "Curricular: no stage solved.",
              f"Hardest height {df.height.iloc[-1]:.2f} m: curricular "
              f"{'solved' if df.curricular_success.iloc[-1] else 'NOT solved'}, vanilla "
              f"{'solved' if df.vanilla_success.iloc[-1] else 'NOT solved'}.", ""]
    return "\n".join(lines)


def plot_curves(hist_cur, hist_van, task: str):
    """Best-so-far objective of the stage being optimised vs cumulative evaluations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.2))
    for k, g in hist_cur.groupby("stage"):
        ax.plot(g.evaluations, g.best_so_far, color="C0", lw=1.5, label="curricular (stage being solved)" if k == 0 else None)
        ax.axvline(g.evaluations.iloc[-1], color="C0", lw=0.4, alpha=0.4)
        ax.text(g.evaluations.iloc[0], g.best_so_far.iloc[-1], f"{g.height.iloc[0]:.2f}",
                fontsize=7, color="C0", va="bottom")
    ax.plot(hist_van.evaluations, hist_van.best_so_far, color="C3", lw=1.5,
            label=f"vanilla (h = {hist_van.height.iloc[0]:.2f} m only)")
    for h, c in ((hist_cur, "C0"), (hist_van, "C3")):
        first = h[h.best_success].groupby("stage").head(1)
        ax.scatter(first.evaluations, first.best_so_far, color=c, marker="*", s=60, zorder=3)
    ax.scatter([], [], color="k", marker="*", label="first success of a stage")
    ax.set_xlabel("CMA-ES evaluations (cumulative)")
    ax.set_ylabel("best objective so far (lower is better)")
    ax.set_title(f"{task}: objective over evaluations (numbers: stage height, m)")
    ax.legend(fontsize=8)
    # highest height solved over evaluations
    solved = hist_cur[hist_cur.best_success]
    first = solved.groupby("stage").evaluations.min()
    hs = hist_cur.groupby("stage").height.first()
    xs, ys = [0], [np.nan]
    best = -np.inf
    for k in first.index:
        best = max(best, hs[k])
        xs.append(first[k]); ys.append(best)
    xs.append(hist_cur.evaluations.max()); ys.append(ys[-1])
    ax2.step(xs, ys, where="post", color="C0", label="curricular")
    vs = hist_van[hist_van.best_success]
    if len(vs):
        ax2.step([0, vs.evaluations.min(), hist_van.evaluations.max()], [np.nan, hist_van.height.iloc[0]] * 1 + [hist_van.height.iloc[0]],
                 where="post", color="C3", label="vanilla")
    else:
        ax2.plot([], [], color="C3", label="vanilla: never solved")
    ax2.set_ylim(-0.02, 0.45)
    ax2.set_xlim(0, max(hist_cur.evaluations.max(), hist_van.evaluations.max()))
    ax2.set_xlabel("CMA-ES evaluations (cumulative)")
    ax2.set_ylabel("highest block height solved (m)")
    ax2.set_title("highest height solved")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig


def write_comparison(out: Path, reports: Path | None = None, log: Callable[[str], None] = print,
                     task: str | None = None):
    import pandas as pd

    from bench.io import atomic_path, atomic_write_csv, atomic_write_text, read_json

    out = Path(out)
    mc = read_json(out / "curricular" / "manifest.json")
    mv = read_json(out / "vanilla" / "manifest.json")
    df = comparison_table(out, task)
    md = table_markdown(df, mc["task"], mc, mv)
    fig = plot_curves(pd.read_csv(out / "curricular" / "history.csv"), pd.read_csv(out / "vanilla" / "history.csv"),
                      mc["task"])
    targets = [out] + ([Path(reports)] if reports else [])
    for d in targets:
        prefix = "" if d == out else f"{mc['task']}_"
        atomic_write_csv(d / f"{prefix}comparison.csv", df)
        atomic_write_text(d / f"{prefix}comparison.md", md)
        with atomic_path(d / f"{prefix}curves.png", suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    log(md)
    return df


def render_frames(buffer_path: Path, stage: int = -1, n: int = 6, width: int = 320, height: int = 240):
    """Render ``n`` frames of a stored trajectory (needs MUJOCO_GL=egl or osmesa)."""
    from bench.cto.buffer import load_buffer
    import mujoco

    buf = load_buffer(buffer_path)
    k = stage % len(buf)
    tr = buf.trajectory(k)
    env = buf.make_env(render_mode="rgb_array", width=width, height_px=height)
    env.reset(seed=buf.manifest["reset_seed"], options=buf.manifest["stages"][k]["reset_options"])
    L = len(tr["actions"])
    fs = buf.manifest["stages"][k]["first_success_step"]
    end = min(L, fs + 3) if fs >= 0 else L
    picks = set(np.linspace(0, end, n).round().astype(int).tolist())
    frames = []
    if 0 in picks:
        frames.append((0, env.render()))
    for t in range(end):
        env.step(tr["actions"][t])
        if t + 1 in picks:
            frames.append((t + 1, env.render()))
    env.close()
    del mujoco
    return frames, buf, k


def plot_strip(frames, title: str, dt: float = 0.03):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(frames), figsize=(2.6 * len(frames), 2.4))
    for ax, (t, img) in zip(np.atleast_1d(axes), frames):
        ax.imshow(img)
        ax.set_title(f"t = {t * dt:.2f} s", fontsize=8)
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def write_strip(out: Path, reports: Path | None = None, stage: int | None = None, task: str | None = None) -> Path:
    """Picture strip of the hardest solved stage of ``<out>/curricular`` (or ``stage``)."""
    import matplotlib.pyplot as plt

    from bench.cto.buffer import load_buffer
    from bench.io import atomic_path

    out = Path(out)
    buf = load_buffer(out / "curricular", task=task)
    if stage is None:
        ok = np.flatnonzero(buf.arrays["is_success"])
        stage = int(ok[-1]) if ok.size else len(buf) - 1
    frames, buf, k = render_frames(out / "curricular", stage)
    st = buf.manifest["stages"][k]
    fig = plot_strip(frames, f"{buf.task} h = {st['height']:.2f} m (stage {k}), success {st['is_success']}")
    paths = [out / "strip.png"] + ([Path(reports) / f"{buf.task}_strip.png"] if reports else [])
    for p in paths:
        with atomic_path(p, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return paths[0]


def _first_success_evals(hist, stage: int) -> int | None:
    h = hist[(hist.stage == stage) & (hist.gen_successes > 0)]
    return int(h.evaluations.iloc[0]) if len(h) else None


def seeds_summary(outs: list[Path]):
    """One row per (task, seed) run folder: hardest-height success and evaluations to it."""
    import pandas as pd

    from bench.io import read_json

    rows = []
    for out in outs:
        out = Path(out)
        mc = read_json(out / "curricular" / "manifest.json")
        mv = read_json(out / "vanilla" / "manifest.json")
        hc = pd.read_csv(out / "curricular" / "history.csv")
        hv = pd.read_csv(out / "vanilla" / "history.csv")
        last = len(mc["stages"]) - 1
        rows.append({"task": mc["task"], "seed": mc["seed"], "run": shown_path(out), "evaluations": mc["evaluations"],
                     "curricular_stages_solved": mc["stages_solved"], "stages": len(mc["stages"]),
                     "curricular_highest_solved": mc["highest_height_solved"],
                     "curricular_hardest_solved": mc["hardest_solved"],
                     "curricular_hardest_objective": round(mc["stages"][-1]["best_objective"], 3),
                     "curricular_evals_to_hardest_success": _first_success_evals(hc, last),
                     "vanilla_hardest_solved": mv["hardest_solved"],
                     "vanilla_hardest_objective": round(mv["stages"][0]["best_objective"], 3),
                     "vanilla_evals_to_hardest_success": _first_success_evals(hv, 0),
                     "curricular_wall_s": mc["wall_time_s"], "vanilla_wall_s": mv["wall_time_s"]})
    return pd.DataFrame(rows).sort_values(["task", "seed"]).reset_index(drop=True)


def seeds_markdown(df) -> str:
    lines = ["# CTO: curricular vs vanilla CMA-ES over seeds (hardest height, same total evaluations)", "",
             "Each row is one `bench cto` run (curricular run, then vanilla CMA-ES on the hardest height "
             "alone from standing with the curricular run's total number of evaluations). "
             "'evals to success' counts evaluations until the first population member that succeeds at the "
             "hardest height (curricular: cumulative over all stages).", "",
             "| task | seed | evaluations (each) | curricular stages solved | curricular hardest solved "
             "| curricular evals to success | vanilla hardest solved | vanilla evals to success "
             "| curricular / vanilla best objective |",
             "|---|---|---|---|---|---|---|---|---|"]
    fmt = lambda v: "-" if v is None or (isinstance(v, float) and np.isnan(v)) else str(int(v))  # noqa: E731
    for r in df.itertuples():
        lines.append(f"| {r.task} | {r.seed} | {r.evaluations} | {r.curricular_stages_solved}/{r.stages} "
                     f"| {'yes' if r.curricular_hardest_solved else 'no'} | {fmt(r.curricular_evals_to_hardest_success)} "
                     f"| {'yes' if r.vanilla_hardest_solved else 'no'} | {fmt(r.vanilla_evals_to_hardest_success)} "
                     f"| {r.curricular_hardest_objective:.1f} / {r.vanilla_hardest_objective:.1f} |")
    lines.append("")
    for task, g in df.groupby("task"):
        lines.append(f"{task}: curricular solved the hardest height in {int(g.curricular_hardest_solved.sum())}/{len(g)} "
                     f"seeds, vanilla in {int(g.vanilla_hardest_solved.sum())}/{len(g)}.")
    return "\n".join(lines) + "\n"


def write_seeds_summary(outs: list[Path], reports: Path) -> Path:
    from bench.io import atomic_write_csv, atomic_write_text

    df = seeds_summary(outs)
    atomic_write_csv(Path(reports) / "seeds.csv", df)
    atomic_write_text(Path(reports) / "seeds.md", seeds_markdown(df))
    return Path(reports) / "seeds.md"
