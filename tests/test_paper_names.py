"""The three papers are named by their content (issue 29): paper 000 (CTO-RL on Laikago, grid
paper-cto-rl), paper 001 (TPE on BipedalWalker, paper-tpe), paper 002 (VPG/TRPO/PPO on MuJoCo,
paper-pg).  Called "seed" plus their number they read like random seeds (results/seed001-tuned/
.../seed1/), so no text of the suite outside results/ and reports/ says so any more; those two hold
committed outputs, kept byte for byte; the folder and script names (seed001) and the old preset
and search-space names (seed001, seed001_ppo: aliases of paper-tpe, paper-tpe_ppo) stay (docs/usage.md,
"The studies")."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OLD_NAME = re.compile(r"\bseed[ -]00[012]\b", re.IGNORECASE)  # a paper called by its old name
OUTPUTS = ("results/", "reports/")  # committed outputs: never edited
KEPT = {
    # research scripts whose text is written into committed reports (reports/seed001/summary.md,
    # reports/seed002/summary.md, .../tuned/compare.md): a rerun must regenerate them byte for byte
    "scripts/seed001/summarize.py",
    "scripts/seed002/summarize.py",
    "scripts/compare_presets.py",
    # asserts the command line that scripts/compare_presets.py writes into compare.md (its --seed flag
    # takes a paper's number)
    "tests/report/test_compare_presets.py",
}


def _suite_text_files():
    """Every tracked or new (not ignored) text file outside results/ and reports/."""
    try:
        names = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                               capture_output=True, check=True).stdout.split(b"\0")
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    for name in filter(None, (n.decode() for n in names)):
        path = ROOT / name
        if name.startswith(OUTPUTS) or name in KEPT or not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" not in data[:8192]:  # binary files (PNG, zip, npz) skipped
            yield name, data.decode("utf-8", errors="replace")


def test_no_text_outside_the_committed_outputs_calls_a_paper_by_its_seed_number():
    found = [f"{name}:{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)}"
             for name, text in _suite_text_files() for m in OLD_NAME.finditer(text)]
    assert not found, (f"{len(found)} mentions of a paper by its old name; say 'paper 001 (TPE on BipedalWalker)' "
                       f"or 'paper 001' instead:\n" + "\n".join(found[:30]))


def _old(number: str, sep: str = " ", word: str = "seed") -> str:
    """An old name, assembled so that this file says none itself."""
    return f"{word}{sep}{number}"


def test_the_check_sees_each_spelling_and_spares_names_and_random_seeds():
    for text in (f"{_old('000')}'s task", f"{_old('001', word='Seed')} Table 2", f"the {_old('002', '-')} rates",
                 f"({_old('001')})"):
        assert OLD_NAME.search(text), text
    for text in ("preset seed001", "results/seed001-tuned/x/seed1", "seed 0", "seed 10", _old("0010"),
                 "--space seed001_ppo", "paper 001"):
        assert not OLD_NAME.search(text), text
    assert all((ROOT / name).is_file() for name in KEPT)  # no stale entry in the allow list
