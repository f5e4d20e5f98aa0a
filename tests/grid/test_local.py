"""The local engine: a SIGKILLed worker fails only its cell (bug 5), retries, resume, --status."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import pytest

from bench.grid.run import plan, status_lines
from bench.grid.spec import from_dict
from bench.grid.state import read_grid_manifest

from .helpers import (PPO_TINY, REPO, alive, bench_cmd, cells, children, descendants, kill_all, manifest,
                      no_partial_files, run_bench, wait_for)

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


STEPS = "4096"  # a few seconds of training per cell (5 s on a loaded 2-core machine): long enough to be killed mid-training


def _grid_args(out, seeds="0-2", timesteps=STEPS, *extra):
    return ["grid", "--envs", "Pendulum-v1", "--algos", "ppo", "--seeds", seeds, "--timesteps", timesteps,
            "--episodes", "1", "--eval-freq", "0", "--workers", "2", "--out", str(out), "--allow-dirty",
            *PPO_TINY, *extra]


def _kill_one_worker(proc, out) -> int:
    """SIGKILL a spawn worker of ``proc`` while it trains (see :func:`_training_worker`)."""
    pid = _training_worker(proc, out)
    os.kill(pid, signal.SIGKILL)
    return pid


def _training_worker(proc, out) -> int:
    """A spawn worker of ``proc`` that is training: the one holding a monitor.csv under ``out``
    open (SB3's Monitor keeps it open during training). No sleep: a fast machine that finishes a
    cell before a fixed delay would otherwise leave nothing to find."""
    def training_worker():
        for pid in children(proc.pid):
            if "spawn_main" not in _cmd(pid):
                continue
            try:
                targets = [os.readlink(f"/proc/{pid}/fd/{fd}") for fd in os.listdir(f"/proc/{pid}/fd")]
            except OSError:  # the process ended meanwhile
                continue
            if any(t.startswith(str(Path(out).resolve())) and t.endswith("monitor.csv") for t in targets):
                return pid
        return None

    return wait_for(training_worker, 120, "a spawn worker training a cell", step=0.02)


def _cmd(pid):
    from .helpers import cmdline

    return cmdline(pid)


@pytest.mark.parametrize("retries", [0, 1])
def test_sigkilled_worker_fails_only_its_cell(tmp_path, retries):
    out = tmp_path / "out"
    proc = subprocess.Popen(bench_cmd(*_grid_args(out, "0-2", STEPS, "--retries", str(retries))), cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _kill_one_worker(proc, out)
    stdout, stderr = proc.communicate(timeout=240)
    states = {rd.name: manifest(rd) for rd in cells(out)}
    assert len(states) == 3, stdout + stderr
    failed = {k: m for k, m in states.items() if m["status"] == "failed"}
    if retries == 0:
        assert proc.returncode == 1, stdout + stderr
        assert len(failed) == 1, states
        (name, m), = failed.items()
        assert m["error"] == "worker died (signal 9)"
        assert f"Pendulum-v1/ppo/{name} (worker died (signal 9))" in stdout  # the failed cell is named
        assert "2/3 cells complete" in stdout
        others = [m for k, m in states.items() if k != name]
    else:
        assert proc.returncode == 0, stdout + stderr
        assert not failed and "retry 1/1" in stdout
        attempts = sorted(c["attempts"] for c in read_grid_manifest(out)["cells"].values())
        assert attempts == [1, 1, 2]
        others = list(states.values())
    assert all(m["status"] == "complete" and m["steps_done"] == int(STEPS) for m in others)
    assert "Traceback" not in stderr and "BrokenProcessPool" not in stdout + stderr
    assert not no_partial_files(out)


def test_sigterm_stops_the_grid_and_every_worker(tmp_path):
    """`kill PID` (SIGTERM, as `timeout` or a scheduler's cancel sends) stops the driver like Ctrl-C:
    its workers stop with it instead of training on, orphaned; the cell that was training is marked
    interrupted and the grid's manifest no longer names a live driver (bug: Python's default SIGTERM
    skipped all clean-up)."""
    out = tmp_path / "out"
    proc = subprocess.Popen(bench_cmd(*_grid_args(out, "0-1", "2000000")), cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers = []
    try:
        training = _training_worker(proc, out)
        learning = wait_for(lambda: [rd for rd in cells(out) if _episodes_done(rd)], 120,
                            "a cell with a finished episode (inside model.learn)")[0]
        workers = descendants(proc.pid)
        assert training in workers
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=90)
        assert proc.returncode == 143, stdout + stderr
        assert stderr.strip().splitlines()[-1] == "interrupted (SIGTERM)", stderr
        wait_for(lambda: not any(alive(pid) for pid in workers), 30, "every worker to end")
    finally:
        kill_all([proc.pid, *workers, *descendants(proc.pid)])
    states = {rd.name: manifest(rd) for rd in cells(out)}  # a cell still in its set-up left no manifest
    assert learning.name in states and all(m["status"] == "interrupted" for m in states.values()), states
    assert all(m["steps_done"] < 2_000_000 and "session" not in m for m in states.values())
    gm = json.loads((out / "grid.json").read_text())
    assert gm["driver"] is None and "finished" in gm["sessions"][-1]
    assert "Traceback" not in stderr, stderr
    assert not no_partial_files(out)


def _episodes_done(run_dir: Path) -> int:
    try:  # monitor.csv: a JSON comment line, the header, then one line per finished episode
        return max(0, len((run_dir / "monitor.csv").read_text().splitlines()) - 2)
    except OSError:
        return 0


def test_train_seeds_dead_worker(tmp_path):
    """`bench train --seeds 0-1 --workers 2` uses the same engine: the healthy seed finishes."""
    out = tmp_path / "runs"
    proc = subprocess.Popen(bench_cmd("train", "--algo", "ppo", "--env", "Pendulum-v1", "--seeds", "0-1",
                                      "--workers", "2", "--timesteps", STEPS, "--eval-freq", "0",
                                      "--out", str(out), *PPO_TINY), cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _kill_one_worker(proc, out)
    stdout, stderr = proc.communicate(timeout=240)
    statuses = sorted(manifest(rd)["status"] for rd in cells(out))
    assert proc.returncode == 1 and statuses == ["complete", "failed"], stdout + stderr
    assert "FAILED worker died (signal 9)" in stdout


def _tiny_grid(tmp_path):
    return from_dict({"envs": ["Pendulum-v1"], "algos": ["ppo"], "seeds": [0], "timesteps": 128,
                      "algo_overrides": {"ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1}},
                      "eval": {"freq": 64, "episodes": 1}, "test_episodes": 1}, name="t")


def test_plan_and_status_follow_the_run_folders(tmp_path):
    grid = _tiny_grid(tmp_path)
    out = tmp_path / "out"
    assert [c.action for c in plan(grid, out)] == ["train"]
    assert status_lines(grid, out)[-1] == "done 0, running 0, failed 0, left 1 of 1 cells; 0/128 steps"
    res = run_bench("grid", "--grid", _dump(tmp_path, grid), "--out", str(out), "--allow-dirty", "--workers", "1")
    assert res.returncode == 0, res.stdout + res.stderr
    assert [c.action for c in plan(grid, out)] == ["skip"]
    assert status_lines(grid, out)[-1] == "done 1, running 0, failed 0, left 0 of 1 cells; 128/128 steps"
    rd = cells(out)[0]
    (rd / "test_episodes.csv").unlink()  # only the evaluation changed: evaluate, do not retrain
    assert [c.action for c in plan(grid, out)] == ["evaluate"]
    # an interrupted cell resumes from its checkpoint; without one it restarts
    m = manifest(rd)
    m.update(status="running")
    (rd / "manifest.json").write_text(json.dumps(m))
    assert [(c.state.status, c.action) for c in plan(grid, out)] == [("interrupted", "resume")]
    assert "interrupted; resumes from checkpoint" in "\n".join(status_lines(grid, out))
    # while a live grid trains the cell, --status reports it running and a second grid refuses it
    import socket

    from bench.errors import UserError
    from bench.grid.state import read_grid_manifest as _read, write_grid_manifest

    gm = _read(out)
    write_grid_manifest(out, {**gm, "driver": {"pid": os.getpid(), "hostname": socket.gethostname()}})
    lines = status_lines(grid, out)
    assert lines[-1] == "done 0, running 1, failed 0, left 0 of 1 cells; 128/128 steps"
    assert any(" running " in ln for ln in lines[1:-1])
    with pytest.raises(UserError, match="is being trained by a running grid"):
        plan(grid, out, alive=True)
    write_grid_manifest(out, gm)
    # other hyperparameters for a cell with a run folder: one line, nothing retrained
    changed = from_dict({**_dump_dict(grid), "algo_overrides": {"ppo": {"n_steps": 32, "batch_size": 64,
                                                                        "n_epochs": 1}}}, name="t")
    with pytest.raises(UserError, match="was trained with n_steps=64, the grid now gives 32"):
        plan(changed, out)


def _dump_dict(grid) -> dict:
    d = grid.to_dict()
    for key in ("name", "source"):
        d.pop(key)
    return d


def _dump(tmp_path, grid) -> str:
    import yaml

    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(_dump_dict(grid)))
    return str(path)


def test_dirty_tree_is_refused_without_allow_dirty(tmp_path, monkeypatch, capsys):
    from bench.cli import main

    monkeypatch.setattr("bench.provenance.git_commit", lambda: "abc123-dirty")
    assert main(["grid", "--grid", "smoke", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "uncommitted changes (abc123-dirty)" in err and "--allow-dirty" in err
    assert not (tmp_path / "o").exists()


def test_allow_dirty_marks_the_grid_loudly(tmp_path, monkeypatch, capsys):
    from bench.cli import main

    monkeypatch.setattr("bench.provenance.git_commit", lambda: "abc123-dirty")
    out = tmp_path / "o"
    assert main(["grid", "--envs", "Pendulum-v1", "--algos", "ppo", "--seeds", "0", "--timesteps", "64",
                 "--episodes", "1", "--eval-freq", "0", "--workers", "1", "--out", str(out), "--allow-dirty",
                 "--quiet", *PPO_TINY]) == 0
    err = capsys.readouterr().err
    assert "WARNING: uncommitted changes in the suite's tree (abc123-dirty)" in err  # even with --quiet
    gm = read_grid_manifest(out)
    assert gm["dirty"] is True and gm["git_commit"] == "abc123-dirty" and gm["driver"] is None
    assert gm["sessions"][0]["dirty"] is True and gm["sessions"][0]["finished"]
    assert gm["grid"]["envs"] == ["Pendulum-v1"] and gm["cells"]["Pendulum-v1/ppo/seed0"]["attempts"] == 1


def test_tables_of_the_cells_complete_so_far_train_nothing(tmp_path, capsys):
    import pandas as pd

    from bench.cli import main

    grid = from_dict({**_dump_dict(_tiny_grid(tmp_path)), "seeds": [0, 1, 2]}, name="t")
    spec, out, report = _dump(tmp_path, grid), tmp_path / "out", tmp_path / "interim"
    assert main(["grid", "--grid", spec, "--out", str(out), "--report-dir", str(report), "--tables"]) == 2
    assert f"no grid has run in '{out}' yet" in capsys.readouterr().err and not report.exists()
    res = run_bench("grid", "--grid", spec, "--out", str(out), "--allow-dirty", "--workers", "1")
    assert res.returncode == 0, res.stdout + res.stderr
    seed0, seed1, seed2 = cells(out)
    (seed1 / "test_episodes.csv").unlink()  # trained, not yet evaluated
    m = manifest(seed2)
    m.update(status="interrupted", steps_done=64)
    (seed2 / "manifest.json").write_text(json.dumps(m))
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}

    assert main(["grid", "--grid", spec, "--out", str(out), "--report-dir", str(report), "--tables"]) == 0
    printed = capsys.readouterr().out
    episodes = pd.read_csv(report / "episodes.csv")
    assert episodes["seed"].tolist() == [0] and episodes["return"].iloc[0] == pytest.approx(
        pd.read_csv(seed0 / "test_episodes.csv")["return"].iloc[0])
    skipped = dict(pd.read_csv(report / "skipped.csv").itertuples(index=False, name=None))
    assert skipped == {seed1.relative_to(out).as_posix(): "trained, test episodes not played yet",  # bench.paths
                       seed2.relative_to(out).as_posix(): "not complete yet (interrupted, 64/128 steps)"}
    assert "1/3 cells complete" in printed and "2 cell(s) not in these tables yet" in printed
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before  # nothing trained or rewritten
    assert main(["grid", "--grid", spec, "--out", str(out), "--status", "--tables"]) == 2
    assert "--status and --tables exclude each other" in capsys.readouterr().err
