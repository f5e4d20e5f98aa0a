"""Grid mends of issues 31/32 that need no training: duplicate names, the grid-file blame, a corrupt
grid.json, the recorded grid for --status, the per-cell ETA, the trained-steps budget line, the
Ray scratch clean-up."""

from __future__ import annotations

import json
import os

import pytest

from bench.cli import main
from bench.errors import UserError
from bench.grid.eta import GridProgress
from bench.grid.spec import budget_note, from_dict, load_grid
from bench.grid.state import read_grid_manifest, record_attempt, record_found, CellState

BASE = "envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: 3000\nalgo_overrides: {ppo: {n_steps: 2048}}\n"


def _write(tmp_path, text, name="g.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("envs: [Pendulum-v1, Pendulum-v1]\nalgos: [ppo]\ntimesteps: 10\n", "names env Pendulum-v1 more than once in 'envs'"),
    ("envs: [Pendulum-v1]\nalgos: [ppo, PPO]\ntimesteps: 10\n", "names algo ppo more than once in 'algos'"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\nseeds: [0, 1, 1]\ntimesteps: 10\n",
     "'seeds' in grid '{path}' names seed 1 more than once"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\nseeds: x-y\ntimesteps: 10\n", "'seeds' in grid '{path}' must look like"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: 10\noverrides: {gamma: 5}\n",
     "'gamma' (overrides of grid '{path}') = 5.0 is out of range"),
])
def test_grid_file_errors_name_the_file_not_the_flags(tmp_path, capsys, text, message):
    """A cell named twice was trained once and counted twice (or failed with 1 worker); a grid
    file's bad seeds or overrides blamed --seeds / --set."""
    path = _write(tmp_path, text)
    assert main(["grid", "--grid", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message.format(path=path) in err, err
    assert "--set" not in err and "--seeds" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("flags, message", [
    (["--envs", "Pendulum-v1,Pendulum-v1"], "--envs names Pendulum-v1 more than once"),
    (["--algos", "ppo,a2c,ppo"], "--algos names ppo more than once"),
    (["--seeds", "0-2,1"], "--seeds names seed 1 more than once"),
    (["--algos", "ppo", "--set", "gamma=5"], "'gamma' (--set) = 5.0 is out of range"),
])
def test_one_off_flags_refuse_duplicates_and_name_themselves(tmp_path, capsys, flags, message):
    argv = ["grid", "--envs", "Pendulum-v1", "--algos", "ppo", "--timesteps", "64", "--out", str(tmp_path / "o")]
    assert main(argv + flags) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "o").exists()


def test_a_folder_given_as_the_grid_file_says_it_is_a_folder(tmp_path):
    with pytest.raises(UserError, match=r"grid file '.*' is a folder, not a YAML file"):
        load_grid(tmp_path)


def test_corrupt_grid_manifest_is_an_error_not_a_fresh_start(tmp_path, capsys):
    out = tmp_path / "g"
    out.mkdir()
    (out / "grid.json").write_text('{"schema": 1, "dirty": true, "sessions": [')  # truncated
    before = (out / "grid.json").read_bytes()
    args = ["grid", "--envs", "Pendulum-v1", "--algos", "ppo", "--timesteps", "64", "--out", str(out),
            "--allow-dirty"]
    for extra in ([], ["--status"], ["--tables"]):
        assert main(args + extra) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"grid manifest '{out / 'grid.json'}' is unreadable" in err, err
        assert "move it away to start a new record" in err
    assert (out / "grid.json").read_bytes() == before and sorted(p.name for p in out.iterdir()) == ["grid.json"]


def test_cell_history_keeps_every_attempt_and_old_entries_load():
    gm = {"sessions": [{}], "cells": {"E/a/seed0": {"attempts": 1, "status": "complete", "error": None}}}
    record_attempt(gm, "E/a/seed1", "train", "failed", "worker died (signal 9)")
    gm["sessions"].append({})
    record_attempt(gm, "E/a/seed1", "resume", "complete", None, 4096)
    record_found(gm, "E/a/seed2", CellState("done", 4096, manifest={"status": "complete"}))
    record_found(gm, "E/a/seed0", CellState("done", 4096))  # listed already: left as it is
    cell = gm["cells"]["E/a/seed1"]
    assert cell["attempts"] == 2 and cell["status"] == "complete"
    assert [(h["session"], h["action"], h["status"]) for h in cell["history"]] == [
        (0, "train", "failed"), (1, "resume", "complete")]
    assert gm["cells"]["E/a/seed0"] == {"attempts": 1, "status": "complete", "error": None}
    assert gm["cells"]["E/a/seed2"]["attempts"] == 0 and "complete in its run folder" in gm["cells"]["E/a/seed2"]["found"]


def test_committed_grid_manifests_still_load():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "results"
    found = sorted(root.rglob("grid.json"))
    assert found
    for path in found:
        gm = read_grid_manifest(path.parent)
        assert isinstance(gm["cells"], dict) and isinstance(gm["sessions"], list)


def test_status_reads_the_grid_recorded_in_the_folder(tmp_path, capsys):
    """`--out DIR --status` on a custom grid applied the default main grid ("left 12 of 12")."""
    from bench.grid.state import write_grid_manifest

    out = tmp_path / "g"
    custom = from_dict({"envs": ["Pendulum-v1"], "algos": ["ppo"], "seeds": [0], "timesteps": 64,
                        "test_episodes": 1}, name="custom")
    write_grid_manifest(out, {"schema": 1, "git_commit": "abc", "grid": custom.to_dict(), "sessions": [],
                              "cells": {}, "driver": None})
    assert main(["grid", "--out", str(out), "--status"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("grid custom in ") and "Pendulum-v1 ppo seed0" in lines[1]
    assert lines[-1] == "done 0, running 0, failed 0, left 1 of 1 cells; 0/2,048 steps"  # one rollout
    assert main(["grid", "--grid", "main", "--out", str(out), "--status"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"'{out}' holds grid custom (grid.json), whose envs differ" in err


def test_status_and_the_live_line_count_a_running_cell_alike(tmp_path):
    """--status said 0/3,000 (the manifest's last checkpoint) where the live line said 8,992 (the
    Monitor's finished episodes): both count the Monitor now."""
    import socket

    from bench.grid.engines import running_steps
    from bench.grid.run import status_lines
    from bench.grid.state import write_grid_manifest

    grid = from_dict({"envs": ["Pendulum-v1"], "algos": ["ppo"], "seeds": [0], "timesteps": 4096,
                      "algo_overrides": {"ppo": {"n_steps": 64}}}, name="t")
    rd = tmp_path / "g" / "Pendulum-v1" / "ppo" / "seed0"
    rd.mkdir(parents=True)
    (rd / "manifest.json").write_text(json.dumps({"status": "running", "steps_done": 0, "timesteps": 4096}))
    (rd / "monitor.csv").write_text('#{"t_start": 0}\nr,l,t\n' + "-1,200,1\n" * 7)
    write_grid_manifest(tmp_path / "g", {"grid": grid.to_dict(), "sessions": [], "cells": {},
                                         "driver": {"pid": os.getpid(), "hostname": socket.gethostname()}})
    lines = status_lines(grid, tmp_path / "g")
    assert running_steps(rd, 4096) == 1400
    assert "running" in lines[1] and "1,400/4,096 steps" in lines[1]
    assert lines[-1].endswith("1,400/4,096 steps")


def test_eta_is_per_cell_and_per_algorithm():
    """A pooled rate said minutes for SAC cells 20x slower than the PPO ones."""
    class Clock:
        t = 0.0

        def __call__(self):
            return self.t

    clock = Clock()
    p = GridProgress(4, total_steps=4 * 10_000, workers=2, clock=clock)
    for key, algo in (("ppo0", "ppo"), ("sac0", "sac"), ("ppo1", "ppo"), ("sac1", "sac")):
        p.plan(key, algo, 10_000)
    p.start()
    p.cell_started("ppo0")
    p.cell_started("sac0")
    clock.t = 10.0
    p.cell_steps("ppo0", 5_000)   # 500 steps/s
    p.cell_steps("sac0", 250)     # 25 steps/s
    p.update(running=2, running_steps=5_250)
    # running: ppo0 10 s left, sac0 390 s; queued at their algorithm's rate: ppo1 20 s, sac1 400 s
    assert p.eta() == pytest.approx(max(390, (10 + 390 + 20 + 400) / 2))
    assert p.eta() > 10 * (40_000 - 5_250) / 5_250  # far more than the pooled estimate (66 s)
    p.cell_done("ppo0")
    assert p.eta() == pytest.approx(max(390, (390 + 20 + 400) / 2))


def test_budget_line_prints_the_steps_the_cells_train(tmp_path):
    """"3000 steps = 2 policy updates" where the cells trained 4 096."""
    lines = budget_note(load_grid(_write(tmp_path, BASE)))
    assert lines == ["Pendulum-v1 ppo: 4096 steps (3000 asked, rounded up to whole rollouts of 2048 steps) = "
                     "2 policy updates (rollouts of 2048 steps)"]


def test_stale_ray_scratch_folders_are_removed(tmp_path):
    import socket
    import subprocess
    import sys

    from bench.grid.ray_engine import SCRATCH_PREFIX, remove_stale_scratch

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    host = socket.gethostname()
    stale = tmp_path / f"{SCRATCH_PREFIX}{host}-{dead}-abc"
    live = tmp_path / f"{SCRATCH_PREFIX}{host}-{os.getppid()}-def"
    other = tmp_path / f"{SCRATCH_PREFIX}otherhost-{dead}-ghi"
    for d in (stale, live, other):
        (d / "Pendulum-v1").mkdir(parents=True)
    assert remove_stale_scratch(tmp_path) == [stale]
    assert not stale.exists() and live.exists() and other.exists()
