"""The import layers declared in pyproject.toml ([tool.importlinter]) hold, and the check catches a
new violation: every test run (and so CI) runs import-linter's contracts, and a copy of the
packages with an upward import, an import of bench from envs and a new cycle breaks all three."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINT = "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"


def _lint(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on the packages under ``root`` with ``root``'s pyproject.toml (this Python)."""
    return subprocess.run([sys.executable, "-c", LINT, "--config", str(root / "pyproject.toml"), "--no-cache",
                           "--no-logo"], cwd=root, env={**os.environ, "PYTHONPATH": str(root)},
                          capture_output=True, text=True, timeout=120)


def test_the_import_contracts_are_kept():
    p = _lint(ROOT)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert "Contracts: 3 kept, 0 broken." in p.stdout
    for name in ("bench: commands -> pipelines -> core KEPT", "envs never imports bench KEPT",
                 "no import cycle between sibling modules or packages KEPT"):
        assert name in p.stdout


def test_a_new_upward_import_a_bench_import_in_envs_and_a_cycle_break_the_contracts(tmp_path):
    skip = shutil.ignore_patterns("__pycache__", "*.npz", "*.xml", "*.yaml")
    for pkg in ("bench", "envs"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=skip)
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")

    def add(path: str, line: str) -> None:
        f = tmp_path / path
        f.write_text(f.read_text() + "\n" + line + "\n")

    add("bench/errors.py", "from bench import cli  # noqa")                 # the bottom layer reaches the top
    add("envs/laikago/aids.py", "import bench.registry  # noqa")            # envs imports bench
    add("bench/grid/engines.py", "from bench.grid.run import plan  # noqa")  # engines <-> run again
    p = _lint(tmp_path)
    assert p.returncode == 1, p.stdout[-3000:] + p.stderr[-2000:]
    assert "Contracts: 0 kept, 3 broken." in p.stdout
    assert "bench.errors is not allowed to import bench.cli" in p.stdout
    assert "envs is not allowed to import bench" in p.stdout and "envs.laikago.aids -> bench.registry" in p.stdout
    assert "No cycles are allowed in bench.grid." in p.stdout and "- .run -> .engines (1 import)" in p.stdout
