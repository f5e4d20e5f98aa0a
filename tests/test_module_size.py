"""No module under bench/ or envs/ is longer than MAX_LINES (issue 29: split along the seams instead)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 400

# Modules allowed over MAX_LINES for now, each with who owns shrinking it (issue 29). A file that
# drops to MAX_LINES or below must leave this list (the second test says so), so it cannot grow back.
ALLOWED: dict[str, str] = {}


def _lengths() -> dict[str, int]:
    return {p.relative_to(ROOT).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
            for pkg in ("bench", "envs") for p in sorted((ROOT / pkg).rglob("*.py"))}


def test_no_module_is_over_the_limit():
    over = {f: n for f, n in _lengths().items() if n > MAX_LINES and f not in ALLOWED}
    assert not over, (f"over {MAX_LINES} lines: {over}; split them along their seams "
                      "(CONTRIBUTING.md, Modules)")


def test_the_allow_list_names_only_files_still_over_the_limit():
    lengths = _lengths()
    stale = {f: lengths.get(f) for f in ALLOWED if lengths.get(f, 0) <= MAX_LINES}
    assert not stale, f"no longer over {MAX_LINES} lines (or gone): {stale}; remove them from ALLOWED"
