"""reports/ holds outputs only: the research scripts live in scripts/ (issue 29), and nothing but the
outputs they generated before the move names a script under reports/."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT_PATH = re.compile(r"reports/[\w./-]+\.(?:py|sh)\b")

# Generated before the move, by the scripts' old paths: each records the command that made it, so it
# stays byte for byte as committed (a rerun writes the scripts/ path). Logs under results/ likewise.
GENERATED = {"reports/seed001/summary.md", "reports/seed001/tuned/compare.md", "reports/seed001/tuned/summary.md",
             "reports/seed002/summary.md", "reports/seed002/tuned/compare.md", "reports/seed002/tuned/summary.md",
             "reports/seed002/spinningup.md"}


def test_reports_holds_no_scripts():
    scripts = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "reports").rglob("*")
                     if p.suffix in (".py", ".sh"))
    assert not scripts, f"scripts under reports/: {scripts}; move them to scripts/<report>/"


def test_no_code_or_doc_names_a_script_under_reports():
    files = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", ROOT / "pyproject.toml",
             *(p for folder in ("bench", "envs", "docs", "scripts", "tests", "reports", ".ci")
               for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".sh", ".md", ".yaml", ".toml", "")
               and p.is_file())]
    stale = {}
    for f in files:
        rel = f.relative_to(ROOT).as_posix()
        if rel in GENERATED or "__pycache__" in rel:
            continue
        hits = SCRIPT_PATH.findall(f.read_text(encoding="utf-8", errors="replace"))
        if hits:
            stale[rel] = sorted(set(hits))
    assert not stale, f"paths of scripts under reports/ (now scripts/): {stale}"


def _load(script: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(Path(script).stem, ROOT / script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_moved_scripts_write_into_their_report_folders():
    """Each script that wrote beside itself in reports/<name>/ still reads and writes there."""
    for script, folder, existing in [("scripts/seed001/summarize.py", "reports/seed001", "summary.md"),
                                     ("scripts/seed002/summarize.py", "reports/seed002", "spinningup.csv"),
                                     ("scripts/seed002/spinningup.py", "reports/seed002", "spinningup.md"),
                                     ("scripts/perf/ray_bench.py", "reports/perf", "ray.json"),
                                     ("scripts/tune/Hopper-v5/regenerate.py", "reports/tune/Hopper-v5", "sources.csv")]:
        report = Path(_load(script).REPORT)
        assert report == ROOT / folder, script
        assert (report / existing).is_file(), f"{script}: {report / existing} is missing"


def _module_name(test_file: Path) -> str:
    """The name pytest's default (prepend) import mode gives a test file: dotted up to the first
    folder without an ``__init__.py``."""
    parts, folder = [test_file.stem], test_file.parent
    while (folder / "__init__.py").exists():
        parts.insert(0, folder.name)
        folder = folder.parent
    return ".".join(parts)


def test_test_modules_have_unique_import_names():
    """Two test files with the same import name make pytest stop with 'import file mismatch' when
    both are collected (a test folder without __init__.py and a file named like one elsewhere)."""
    seen: dict[str, list[str]] = {}
    for f in sorted((ROOT / "tests").rglob("test_*.py")):
        seen.setdefault(_module_name(f), []).append(f.relative_to(ROOT).as_posix())
    clashes = {name: files for name, files in seen.items() if len(files) > 1}
    assert not clashes, f"test files sharing an import name (rename one or add __init__.py): {clashes}"
    assert _module_name(ROOT / "tests" / "grid" / "test_campaigns.py") == "grid.test_campaigns"
