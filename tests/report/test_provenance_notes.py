"""Committed runs made from a dirty tree are named as such in a hand-written report (issue 31).

A manifest whose ``git_commit`` ends in ``-dirty`` was written from a checkout with uncommitted
changes, so no commit is known to reproduce it. Every such commit under results/ must appear, next
to the word "dirty", in a hand-written README under reports/ that also names the run's results
folder (``results/<name>``), so a reader of the report that uses the runs learns it.
"""

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
READMES = sorted((ROOT / "reports").rglob("README.md"))


def dirty_runs(results: Path) -> dict[tuple[str, str], list[str]]:
    """(top-level results folder, short commit) -> run folders whose manifest records it dirty."""
    found: dict[tuple[str, str], list[str]] = {}
    for man in sorted(results.rglob("manifest.json")):
        commit = json.loads(man.read_text()).get("git_commit") or ""
        if commit.endswith("-dirty"):
            top = man.relative_to(results).parts[0]
            found.setdefault((top, commit[:7]), []).append(str(man.parent.relative_to(results)))
    return found


def noted(top: str, short: str, texts: list[str]) -> bool:
    near = re.compile(rf"{short}[0-9a-f.]*-dirty|dirty[^\n]{{0,80}}{short}")
    return any(f"results/{top}" in t and near.search(t) for t in texts)


def test_every_dirty_committed_run_is_noted_in_a_report():
    texts = [p.read_text() for p in READMES]
    missing = [f"results/{top} ({short}-dirty): {runs[:3]}"
               for (top, short), runs in dirty_runs(ROOT / "results").items()
               if not noted(top, short, texts)]
    assert not missing, missing


def test_checker_finds_a_dirty_run_and_wants_its_note(tmp_path):
    run = tmp_path / "results" / "demo" / "a" / "seed0"
    run.mkdir(parents=True)
    (run / "manifest.json").write_text(json.dumps({"git_commit": "abcdef0123456789-dirty"}))
    clean = tmp_path / "results" / "demo" / "b" / "seed0"
    clean.mkdir(parents=True)
    (clean / "manifest.json").write_text(json.dumps({"git_commit": "0123456789abcdef"}))
    found = dirty_runs(tmp_path / "results")
    assert found == {("demo", "abcdef0"): ["demo/a/seed0"]}
    assert not noted("demo", "abcdef0", ["results/demo was made at abcdef0, clean"])
    assert not noted("demo", "abcdef0", ["abcdef0-dirty, but the folder is not named"])
    assert noted("demo", "abcdef0", ["results/demo: runs at `abcdef0-dirty`"])
    assert noted("demo", "abcdef0", ["results/demo: made from a dirty tree (abcdef0)"])
