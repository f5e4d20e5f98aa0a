"""Render a computed :class:`bench.report.build.Report` as Markdown and self-contained HTML, and write it.

``write_report`` is the only function in bench.report that writes files (report.md,
report.html, figures/*.png|svg, tables/*.csv and the Markdown copies of the tables a
reader looks at first). Every file is written atomically.
"""

from __future__ import annotations

import base64
import html
import time
from pathlib import Path

from bench.errors import UserError
from bench.io import atomic_path, atomic_write_text
from bench.report.format import fmt as _fmt

#: tables that are also written as Markdown files next to their CSV
MARKDOWN_TABLES = ("aggregate_metrics", "probability_of_improvement", "success_overall", "success_by_parameter",
                   "score_summary", "episode_summary", "references", "problems", "per_run_scores", "throughput",
                   "per_task", "per_task_poi")


# ---------------------------------------------------------------------------------------------- files
def _write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, suffix=path.suffix) as tmp:
        Path(tmp).write_bytes(data)


def _write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)


def _figure_bytes(fig, fmt: str) -> bytes:
    from bench.report.style import save_figure

    return save_figure(fig, fmt)  # the suite's dpi, fixed metadata: the same data gives the same files


# ---------------------------------------------------------------------------------------------- tables
def markdown_table(df, max_rows: int | None = None) -> str:
    """A GitHub-flavoured Markdown table of ``df`` (values formatted, ``|`` escaped)."""
    if df is None or not len(df.columns):
        return "_(empty)_"
    rows = df if max_rows is None else df.head(max_rows)
    esc = lambda s: str(s).replace("|", "\\|").replace("\n", " ")
    lines = ["| " + " | ".join(esc(c) for c in df.columns) + " |",
             "|" + "|".join("---" for _ in df.columns) + "|"]
    for r in rows.itertuples(index=False):
        lines.append("| " + " | ".join(esc(_fmt(v)) for v in r) + " |")
    if max_rows is not None and len(df) > max_rows:
        lines.append(f"\n_({len(df) - max_rows} more rows in the CSV)_")
    return "\n".join(lines)


def html_table(df, max_rows: int | None = None) -> str:
    if df is None or not len(df.columns):
        return "<p><em>(empty)</em></p>"
    rows = df if max_rows is None else df.head(max_rows)
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in r) + "</tr>"
                   for r in rows.itertuples(index=False))
    more = (f"<p><em>({len(df) - max_rows} more rows in the CSV)</em></p>"
            if max_rows is not None and len(df) > max_rows else "")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>{more}"


# ---------------------------------------------------------------------------------------------- layout
def render_markdown(rep) -> str:
    out = []
    for block in rep.blocks:
        kind = block[0]
        if kind in ("h1", "h2", "h3"):
            out.append("#" * int(kind[1]) + " " + block[1])
        elif kind == "p":
            out.append(block[1])
        elif kind == "ul":
            out.append("\n".join(f"- {x}" for x in block[1]))
        elif kind == "table":
            out.append(markdown_table(block[1], max_rows=200))
        elif kind == "figure":
            out.append(f"![{block[2]}](figures/{block[1]}.png)")
        elif kind == "raw":  # (raw, markdown, html): e.g. bench.record's video section
            out.append(block[1])
    return "\n\n".join(out) + "\n"


def _md_inline(text: str) -> str:
    import re

    s = html.escape(text)
    s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", s)


_CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}
th{background:#f3f3f3}img{max-width:100%;height:auto}code{background:#f3f3f3;padding:0 3px}figure{margin:1em 0}"""


def render_html(rep, pngs: dict) -> str:
    """Self-contained HTML page: figures embedded as base64 PNG."""
    out = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>Benchmark report</title>",
           f"<style>{_CSS}</style></head><body>"]
    for block in rep.blocks:
        kind = block[0]
        if kind in ("h1", "h2", "h3"):
            out.append(f"<{kind}>{_md_inline(block[1])}</{kind}>")
        elif kind == "p":
            out.append(f"<p>{_md_inline(block[1])}</p>")
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{_md_inline(x)}</li>" for x in block[1]) + "</ul>")
        elif kind == "table":
            out.append(html_table(block[1], max_rows=500))
        elif kind == "figure":
            data = base64.b64encode(pngs[block[1]]).decode()
            out.append(f"<figure><img alt='{html.escape(block[2])}' src='data:image/png;base64,{data}'>"
                       f"<figcaption>{html.escape(block[2])}</figcaption></figure>")
        elif kind == "raw":
            out.append(block[2])
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(rep, out_dir) -> dict:
    """Write report.md, report.html, figures/*.png|svg, tables/*.csv (+ .md). Returns {kind: [paths]}."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create output folder {out} ({exc.strerror}); "
                        "pass report_dir a writable folder", settings=["report_dir"]) from None
    t = time.perf_counter()
    from bench.report.videos import add_report_videos  # clips of run folders (bench report --videos records them)
    add_report_videos(rep, out, record=bool(rep.settings.get("videos")))
    written = {"figures": [], "tables": [], "report": []}
    pngs = {}
    for name, fig in rep.figures.items():
        pngs[name] = _figure_bytes(fig, "png")
        for fmt, data in (("png", pngs[name]), ("svg", _figure_bytes(fig, "svg"))):
            p = out / "figures" / f"{name}.{fmt}"
            _write_bytes(p, data)
            written["figures"].append(p)
    for name, df in rep.tables.items():
        p = out / "tables" / f"{name}.csv"
        _write_text(p, df.to_csv(index=False))
        written["tables"].append(p)
    md_tables = {blk[2]: blk[1] for blk in rep.blocks if blk[0] == "table"}
    for name in list(MARKDOWN_TABLES) + [k for k in md_tables if k.startswith("success_by_")]:
        if name in md_tables:
            p = out / "tables" / f"{name}.md"
            _write_text(p, markdown_table(md_tables[name]) + "\n")
            written["tables"].append(p)
    _write_text(out / "report.md", render_markdown(rep))
    _write_text(out / "report.html", render_html(rep, pngs))
    written["report"] += [out / "report.md", out / "report.html"]
    rep.timings["write"] = time.perf_counter() - t
    return written
