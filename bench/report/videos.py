"""The report's Videos section: per env and algorithm, the clip of the median-score seed's first test
episode, copied from ``<run>/videos/`` or, with ``bench report --videos``, recorded
(:func:`bench.record.run.record_run`)."""

from __future__ import annotations

from pathlib import Path

from bench.paths import resolve_recorded, shown_path
from bench.record.clips import with_ext
from bench.record.run import clip_name, record_run


def median_seed_runs(runs, scores) -> list[dict]:
    """Per env and algorithm, the run whose score is the median across seeds (the lower middle
    one for an even count): dicts env, algo, seed, run_dir, score."""
    import pandas as pd

    if runs is None or not len(runs) or scores is None or not len(scores):
        return []
    df = runs[["env", "algo", "seed", "run_dir"]].merge(scores[["env", "algo", "seed", "score"]],
                                                        on=["env", "algo", "seed"], how="inner")
    picks = []
    for (env, algo), g in df.groupby(["env", "algo"], sort=True):
        g = g.sort_values(["score", "seed"], kind="stable").reset_index(drop=True)
        row = g.iloc[(len(g) - 1) // 2]
        picks.append({"env": env, "algo": algo, "seed": int(row["seed"]), "run_dir": str(row["run_dir"]),
                      "score": float(row["score"]) if pd.notna(row["score"]) else float("nan")})
    return picks


def report_video_blocks(rep, out_dir, record: bool = False) -> list:
    """Blocks of the report's "Videos" section: per env, one clip per algorithm (the median-score
    seed's first test episode). Clips already in ``<run>/videos/`` are copied into
    ``<out>/videos/``; with ``record`` the missing ones are recorded there. Returns
    [("h2", ...), ("p", ...), ("raw", markdown, html), ...] (empty when there is nothing to show)."""
    import base64
    import html
    import shutil

    from bench.evaluate import TEST_SEED_BASE

    picks = median_seed_runs(rep.tables.get("runs"), rep.tables.get("scores"))
    out_dir = Path(out_dir)
    name = clip_name(TEST_SEED_BASE)
    shown, missing = [], []
    for p in picks:
        run_dir = resolve_recorded(p["run_dir"], rep.runs_dir)
        src = run_dir / "videos" / name
        dest = out_dir / "videos" / p["env"] / f"{p['algo']}-seed{p['seed']}"
        if not with_ext(src, ".mp4").is_file() and record:
            record_run(run_dir, episodes=1, out=with_ext(dest, ".mp4"))
        elif with_ext(src, ".mp4").is_file():
            dest.parent.mkdir(parents=True, exist_ok=True)
            for ext in (".mp4", ".gif", ".json"):
                if with_ext(src, ext).is_file():
                    shutil.copyfile(with_ext(src, ext), with_ext(dest, ext))
        if with_ext(dest, ".mp4").is_file():
            shown.append((p, dest))
        else:
            missing.append(p)
    if not shown:
        return []
    blocks = [("h2", "Videos"),
              ("p", f"Per environment, one clip per algorithm: the first test episode (reset seed {TEST_SEED_BASE}) "
                    "of the seed with the median score, deterministic policy, as `bench evaluate` plays it "
                    "(`bench record`). GIF here (reduced size and frame rate), MP4 beside it in `videos/`.")]
    for env in sorted({p["env"] for p, _ in shown}):
        md, hx = [f"### {env}", ""], [f"<h3>{html.escape(env)}</h3><div style='display:flex;flex-wrap:wrap;gap:8px'>"]
        for p, dest in [(p, d) for p, d in shown if p["env"] == env]:
            rel = dest.relative_to(out_dir).as_posix()
            label = f"{p['algo']} (seed {p['seed']}, score {p['score']:.1f})"
            gif_file = with_ext(dest, ".gif")
            if gif_file.is_file():
                md.append(f"[![{label}]({rel}.gif)]({rel}.mp4) ")
                data = base64.b64encode(gif_file.read_bytes()).decode()
                hx.append(f"<figure style='margin:0'><img alt='{html.escape(label)}' src='data:image/gif;base64,{data}'>"
                          f"<figcaption>{html.escape(label)} <a href='{html.escape(rel)}.mp4'>MP4</a></figcaption>"
                          "</figure>")
            else:
                md.append(f"[{label}]({rel}.mp4) ")
                hx.append(f"<p><a href='{html.escape(rel)}.mp4'>{html.escape(label)}</a></p>")
        hx.append("</div>")
        blocks.append(("raw", "\n".join(md), "\n".join(hx)))
    if missing:
        blocks.append(("ul", [f"no clip for {p['env']} {p['algo']} (seed {p['seed']}): run `bench report --videos` "
                              f"or `bench record --run {shown_path(resolve_recorded(p['run_dir'], rep.runs_dir))}`" for p in missing]))
    return blocks


def add_report_videos(rep, out_dir, record: bool = False) -> None:
    """Insert the Videos section into ``rep.blocks`` before its "Files" section."""
    blocks = report_video_blocks(rep, out_dir, record=record)
    if not blocks:
        return
    at = next((i for i, b in enumerate(rep.blocks) if b[0] == "h2" and b[1] == "Files"), len(rep.blocks))
    rep.blocks[at:at] = blocks
