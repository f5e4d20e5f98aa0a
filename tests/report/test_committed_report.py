"""A committed report is what `bench report` writes today from the committed inputs (issue 31: the
committed reports/cto-rl/seeds012/report predated the per-environment section and the small-n text).

The cheapest committed report is checked: reports/cto-rl/seeds012/report, from the runs and the
episodes table that the analysis commands in bench/grids/cto-rl-campaign.yaml's header name (about
20 s on 2 cores). Text is compared section by section (report.md and every Markdown table), not figure bytes; only the
"generated <time>" line differs. Regenerate a committed report with that command when the report
changes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bench.cli import main

ROOT = Path(__file__).resolve().parents[2]
REPORT = ROOT / "reports/cto-rl/seeds012/report"
RUNS, EPISODES = "results/cto-rl/campaign", "reports/cto-rl/seeds012/evaluate/episodes.csv"
GENERATED = re.compile(r"^- generated \d{4}-\d\d-\d\d \d\d:\d\d;", re.M)

pytestmark = pytest.mark.slow


def _sections(text: str) -> dict[str, str]:
    """report.md cut at its `## ` headings (the header block under the key ''), the time masked."""
    text = GENERATED.sub("- generated <time>;", text)
    parts = re.split(r"^## (.+)$", text, flags=re.M)
    return {"": parts[0], **{parts[i]: parts[i + 1] for i in range(1, len(parts), 2)}}


def _inputs_listing():
    return sorted((p.relative_to(ROOT), p.stat().st_mtime_ns) for d in (ROOT / RUNS, ROOT / EPISODES)
                  for p in ([d] if d.is_file() else d.rglob("*")))


def test_the_committed_cto_rl_report_is_what_bench_report_writes_today(tmp_path, monkeypatch, capsys):
    if not REPORT.is_dir() or not (ROOT / RUNS).is_dir():
        pytest.skip("the committed campaign is not in this checkout")
    monkeypatch.chdir(ROOT)  # the inputs typed as the committed report's command typed them
    before = _inputs_listing()
    assert main(["report", "--runs", RUNS, "--episodes-table", EPISODES, "--report-dir", str(tmp_path / "r"), "--quiet"]) == 0
    assert _inputs_listing() == before  # the committed inputs are only read
    new = tmp_path / "r"
    got, want = _sections((new / "report.md").read_text()), _sections((REPORT / "report.md").read_text())
    assert list(got) == list(want)  # same sections, same order
    for title in want:
        assert got[title] == want[title], f"section '{title or 'header'}' differs from today's bench report"
    tables = sorted(p.name for p in (new / "tables").glob("*.md"))
    assert tables == sorted(p.name for p in (REPORT / "tables").glob("*.md"))
    for name in tables:
        assert (new / "tables" / name).read_text() == (REPORT / "tables" / name).read_text(), name
    assert sorted(p.name for p in (new / "figures").iterdir()) == sorted(p.name for p in (REPORT / "figures").iterdir())
