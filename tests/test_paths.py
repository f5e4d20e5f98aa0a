"""Paths in records (bench.paths, issue 31): writers never record an absolute path of the machine,
readers resolve what they record against the folder it belongs to, and nothing committed names one."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from bench.cli import main
from bench.config import RunSpec
from bench.paths import resolve_recorded, shown_arg, shown_path
from bench.provenance import command_line
from bench.report.data import default_episodes_path
from bench.train import train

ROOT = Path(__file__).resolve().parents[1]
ABSOLUTE = re.compile(r"(?<![\w.~/-])/(work|root|home|tmp)/")
CHECKED = ["results", "reports", "docs", "bench", "README.md"]


def test_shown_path_rules(tmp_path, monkeypatch):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    root = tmp_path / "runs"
    assert shown_path(root / "Hopper-v5/ppo/seed0", root) == "Hopper-v5/ppo/seed0"  # 1: relative to its root
    assert shown_path(Path("results/grid/Hopper-v5/ppo/seed0"), Path("results/grid")) == "Hopper-v5/ppo/seed0"
    assert shown_path(root, root) == "."
    assert shown_path("results/grid") == "results/grid"  # 2: typed relative, kept as typed
    assert shown_path(cwd / "out/tables") == "out/tables"  # 3: under the current folder
    assert shown_path(Path(sys.modules["bench"].__file__).parent / "grids/main.yaml") == "bench/grids/main.yaml"
    assert shown_path(tmp_path / "elsewhere/runs") == "runs"  # 4: only its name
    assert shown_path(tmp_path / "elsewhere/x", root) == "x"  # outside the root: rules 2-4
    assert shown_arg(f"--out={tmp_path}/elsewhere/runs") == "--out=runs"
    assert shown_arg("--timesteps") == "--timesteps" and shown_arg("a/b") == "a/b"
    assert resolve_recorded("Hopper-v5/ppo/seed0", root) == root / "Hopper-v5/ppo/seed0"
    assert resolve_recorded("/old/abs/seed0", root) == Path("/old/abs/seed0")  # older records as they are


def test_command_line_records_no_absolute_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["/some/checkout/bench/__main__.py", "train", "--out", str(tmp_path / "r"),
                                      f"--hyperparams={tmp_path.parent}/best.yaml", "--set", "net_arch=[8]"])
    assert command_line() == "__main__.py train --out r --hyperparams=best.yaml --set net_arch=[8]"


def test_evaluate_records_run_dir_relative_to_runs_and_the_report_resolves_it(tmp_path, monkeypatch, capsys):
    home = tmp_path / "home"
    monkeypatch.setenv("BENCH_HOME", str(home))
    runs = tmp_path / "somewhere/runs"
    monkeypatch.setattr(sys, "argv", ["bench", "train", "--out", str(runs)])
    best = tmp_path / "far/best.yaml"  # a tune report's best file, elsewhere on the machine
    best.parent.mkdir()
    best.write_text("hyperparams:\n  net_arch: [8]\n")
    train(RunSpec(env="ToyTarget-v0", algo="a2c", seed=0, timesteps=64, out=runs, hyperparams_file=best,
                  eval_freq=0, progress=False))
    manifest = (runs / "ToyTarget-v0/a2c/seed0/manifest.json").read_text()
    assert '"command": "bench train --out runs"' in manifest and str(tmp_path) not in manifest
    assert '"hyperparams_file": "best.yaml"' in manifest
    out = home / "reports"  # bench evaluate's default folder, shared by every runs folder
    assert main(["evaluate", "--runs", str(runs), "--episodes", "2", "--report-dir", str(out), "--quiet"]) == 0
    episodes = pd.read_csv(out / "episodes.csv")
    assert episodes["run_dir"].tolist() == ["ToyTarget-v0/a2c/seed0"] * 2
    for f in out.rglob("*"):
        if f.is_file():
            assert str(tmp_path) not in f.read_text(errors="replace"), f
    # the reader resolves run_dir against the runs root: this table covers `runs`, not another folder
    assert (resolve_recorded(episodes["run_dir"].iloc[0], runs) / "manifest.json").is_file()
    assert default_episodes_path(runs) == out / "episodes.csv"
    other = tmp_path / "other/runs"
    (other / "CartPole-v1/ppo/seed0").mkdir(parents=True)
    assert default_episodes_path(other) is None
    # an older table with absolute run_dir still counts for the folder it names
    episodes.assign(run_dir=str(runs / "ToyTarget-v0/a2c/seed0")).to_csv(out / "episodes.csv", index=False)
    assert default_episodes_path(runs) == out / "episodes.csv" and default_episodes_path(other) is None


@pytest.mark.slow
def test_grid_records_paths_relative_to_its_out(tmp_path, monkeypatch, capsys):
    import json

    from tests.grid.helpers import PPO_TINY

    monkeypatch.chdir(tmp_path)
    out = tmp_path / "far/grid"
    args = ["grid", "--envs", "Pendulum-v1", "--algos", "ppo", "--seeds", "0", "--timesteps", "64",
            "--episodes", "1", "--eval-freq", "0", "--workers", "1", "--out", str(out), "--report-dir",
            str(out / "tables"), "--allow-dirty", *PPO_TINY]
    monkeypatch.setattr(sys, "argv", [str(ROOT / "bench/__main__.py"), *args])  # as `python -m bench` types it
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "out far/grid" in printed and "run folders in far/grid/, tables in far/grid/tables/" in printed
    gm = json.loads((out / "grid.json").read_text())
    assert gm["sessions"][-1]["command"].endswith(f"--out far/grid --report-dir far/grid/tables --allow-dirty "
                                                  f"{' '.join(PPO_TINY)}")
    for name in ("grid.json", "Pendulum-v1/ppo/seed0/manifest.json", "Pendulum-v1/ppo/seed0/test_episodes.csv",
                 "tables/episodes.csv"):
        assert str(tmp_path) not in (out / name).read_text(), name
    for table in ("Pendulum-v1/ppo/seed0/test_episodes.csv", "tables/episodes.csv"):
        assert pd.read_csv(out / table)["run_dir"].tolist() == ["Pendulum-v1/ppo/seed0"]


def _tracked_text_files():
    try:
        names = subprocess.run(["git", "ls-files", "-z", "--", *CHECKED], cwd=ROOT, capture_output=True,
                               check=True).stdout.split(b"\0")
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    for name in filter(None, names):
        path = ROOT / name.decode()
        if not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data[:8192]:  # binary (PNG, zip, pickle): skipped
            continue
        yield path, data.decode("utf-8", errors="replace")


def test_no_committed_file_names_an_absolute_path_of_a_machine():
    found = []
    for path, text in _tracked_text_files():
        for m in ABSOLUTE.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            found.append(f"{path.relative_to(ROOT)}:{line}: {text[m.start():m.start() + 60].splitlines()[0]}")
    assert not found, f"{len(found)} absolute paths, e.g.:\n" + "\n".join(found[:20])


def _prefix(top: str) -> str:
    """An absolute prefix such as a machine's scratch folder, assembled so this file names none."""
    return "/" + top + "/"


def test_the_absolute_path_check_sees_each_prefix():
    # each prefix in the contexts records put it (built here, so this file names no machine path itself)
    for top, shape in (("work", "out {}runs/x"), ("root", 'File "{}.pyenv/x.py"'), ("tmp", "--out={}r"),
                       ("home", "'{}u/r'"), ("tmp", "({}x)")):
        text = shape.format(_prefix(top))
        assert ABSOLUTE.search(text), text
    work, tmp = _prefix("work"), _prefix("tmp")
    for text in (f"results/grid{work}x", f"~{tmp}x", f"a.b{tmp}x", f"https://github.com/x{tmp}y", "$MAIN/results"):
        assert not ABSOLUTE.search(text), text
