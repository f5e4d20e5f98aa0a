"""The README's main command in a fresh clone of this repository (issue 10, first section).

The clone is a file:// clone of the committed HEAD of the repository this test file lives in,
so it works the same in CI's clean clone; `python -m bench` runs with cwd = the clone, so the
clone's own package is imported.
"""

from __future__ import annotations

import os
import subprocess

import pandas as pd
import pytest

from .helpers import PPO_TINY, REPO, manifest, run_bench

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


def _git(*args, cwd):
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout


def test_main_command_in_fresh_clone(tmp_path):
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    clone = tmp_path / "clone"
    _git("clone", "--quiet", f"file://{REPO}", str(clone), cwd=tmp_path)
    committed = {p: p.read_bytes() for p in (clone / "results" / "grid").rglob("*") if p.is_file()}
    env = {k: v for k, v in os.environ.items() if k != "BENCH_HOME"}
    env["PYTHONPATH"] = str(clone)
    args = ["grid", "--envs", "Pendulum-v1", "--algos", "ppo", "--seeds", "0", "--timesteps", "256",
            "--episodes", "2", "--eval-freq", "128", "--workers", "1", *PPO_TINY]

    first = run_bench(*args, cwd=clone, env=env)
    assert first.returncode == 0, first.stdout + first.stderr
    cell = clone / "runs" / "grid" / "custom" / "Pendulum-v1" / "ppo" / "seed0"
    m = manifest(cell)
    assert m["status"] == "complete" and m["steps_done"] == 256
    assert not m["git_commit"].endswith("-dirty")  # a clean clone: one commit, no --allow-dirty needed
    tables = clone / "runs" / "grid" / "custom" / "tables"
    episodes = pd.read_csv(tables / "episodes.csv")
    assert len(episodes) == 2 and set(episodes["algo"]) == {"ppo"}
    assert (tables / "aggregate.md").is_file() and (tables / "grid_budget.md").is_file()
    assert "SMOKE budget, not a benchmark result" in first.stdout and "4 policy updates" in first.stdout
    # nothing committed changed, nothing new outside the ignored runs/
    assert _git("status", "--porcelain", cwd=clone).strip() == ""
    assert committed == {p: p.read_bytes() for p in (clone / "results" / "grid").rglob("*") if p.is_file()}

    model_mtime = (cell / "model.zip").stat().st_mtime_ns
    again = run_bench(*args, cwd=clone, env=env)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "1 complete, 0 to train, 0 to evaluate" in again.stdout
    assert (cell / "model.zip").stat().st_mtime_ns == model_mtime
    assert manifest(cell)["sessions"] == m["sessions"]
    # --resume (what the old error message told users) is the same no-op
    resumed = run_bench(*args, "--resume", cwd=clone, env=env)
    assert resumed.returncode == 0 and "0 to train" in resumed.stdout
