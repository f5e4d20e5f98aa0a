"""The built wheel is complete: a non-editable install can tune (issue 10, bug 12).

Builds the wheel from a copy of the source (``pip wheel --no-deps --no-build-isolation``:
no download, nothing written into the working tree), checks its file list, then imports
the unpacked wheel (and only it) in a fresh interpreter, outside the repository.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from bench.registry import ALGOS
from tune_helpers import REPO

SOURCES = ["pyproject.toml", "README.md", "bench", "envs", "studies"]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif (REPO / name).is_file():
            shutil.copy2(REPO / name, src / name)
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                           str(src), "-w", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (whl,) = out.glob("*.whl")
    return whl


def test_wheel_holds_search_spaces_presets_assets_and_buffers(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for algo in ALGOS.values():  # every registered algorithm can find its search space
        assert f"studies/{algo.space_name}.yaml" in names, algo.name
    for f in (REPO / "studies").glob("*.yaml"):
        assert f"studies/{f.name}" in names
    assert "studies/__init__.py" in names and "studies/README.md" in names
    presets = [p.name for p in (REPO / "bench" / "hyperparams").glob("*.yaml")]
    assert presets and all(f"bench/hyperparams/{p}" in names for p in presets)
    assets = [p.relative_to(REPO).as_posix() for p in (REPO / "envs" / "assets").rglob("*") if p.is_file()]
    assert assets and all(a in names for a in assets)
    buffers = REPO / "bench" / "ctorl" / "buffers"
    if buffers.is_dir():  # the two default CTO buffers, once that folder exists
        files = [p.relative_to(REPO).as_posix() for p in buffers.iterdir() if p.suffix in (".npz", ".json")]
        assert files and all(f in names for f in files)
    assert not any(n.endswith(".journal") for n in names)


def test_installed_copy_loads_every_space_and_answers_tune_help(wheel, tmp_path):
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = ("import bench, studies; from bench.registry import ALGOS; from bench.tune.space import load_space; "
            "from bench.tune.storage import default_journal; "
            "assert bench.__file__.startswith(%r), bench.__file__; "
            "print(sorted(a for a in ALGOS if load_space(a).params)); print(default_journal()); "
            # a preset and a space by their old names (bench.config.PRESET_ALIASES) from the installed copy
            "from pathlib import Path; from bench.config import available_presets, resolve_hyperparams as r; "
            "print(available_presets(), r('td3', 'BipedalWalker-v3', 'seed001') == r('td3', 'BipedalWalker-v3', "
            "'paper-tpe'), load_space('ppo', Path('seed001_ppo')).to_dict() == "
            "load_space('ppo', Path('paper-tpe_ppo')).to_dict())" % str(site))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "BENCH_HOME")}
    env["PYTHONPATH"] = str(site)
    run = tmp_path / "cwd"
    run.mkdir()
    proc = subprocess.run([sys.executable, "-c", code], cwd=run, env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    algos, journal, names = proc.stdout.strip().splitlines()
    assert names == "['paper-pg', 'paper-tpe', 'sb3', 'tuned'] True True"
    assert algos == str(sorted(ALGOS))
    assert journal == "runs/studies/bench.journal"  # under the output root, not beside the package
    proc = subprocess.run([sys.executable, "-m", "bench", "tune", "--help"], cwd=run, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "--final-seeds" in proc.stdout, proc.stderr[-2000:]
