"""The committed Markdown (README, docs/, reports/) links only to files that exist and to headings that exist.

Reports are regenerated into other folders (e.g. reports/seed002/tuned/summary.md by the script that
writes reports/seed002/summary.md), so a relative link that is right in one place can break in another.
Anchors follow GitHub's rule: the heading lower-cased, punctuation other than '-' and '_' dropped, spaces
turned into '-'.
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "reports").rglob("*.md")])
LINK = re.compile(r"\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def headings(md: Path) -> set[str]:
    return {slug(h) for h in re.findall(r"^#+ (.*)$", md.read_text(), re.M)}


def broken_links(md: Path) -> list[str]:
    bad = []
    for target in LINK.findall(md.read_text()):
        if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        dest = (md.parent / path) if path else md
        if not dest.exists():
            bad.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in headings(dest):
            bad.append(f"{target}: no heading with that anchor in {dest.name}")
    return bad


def test_slug_matches_github_on_the_headings_we_link():
    assert slug("Preset `tuned`: rl-baselines3-zoo's BipedalWalker-v3 settings, same budgets and seeds") == \
        "preset-tuned-rl-baselines3-zoos-bipedalwalker-v3-settings-same-budgets-and-seeds"
    assert slug("TPE studies (Table 1, Figures 2-6)") == "tpe-studies-table-1-figures-2-6"


def test_checker_reports_a_missing_file_and_a_missing_anchor(tmp_path):
    (tmp_path / "b.md").write_text("# Real heading\n")
    md = tmp_path / "a.md"
    md.write_text("[ok](b.md#real-heading) [gone](c.md) [anchor](b.md#not-there) [web](https://x.org/y)\n")
    assert broken_links(md) == ["c.md: no such file", "b.md#not-there: no heading with that anchor in b.md"]


def test_committed_markdown_links_resolve():
    assert len(DOCS) > 10  # README.md, docs/ and the reports
    assert {"docs/usage.md", "docs/protocol.md", "docs/run-folder.md"} <= {md.relative_to(ROOT).as_posix() for md in DOCS}
    broken = {str(md.relative_to(ROOT)): bad for md in DOCS if (bad := broken_links(md))}
    assert broken == {}
