"""One writer per folder (issue 32): concurrent commands, killed drivers, killed table swaps.

Real processes throughout: a second command on a folder another one is writing stops at once
naming the holder; a SIGKILLed driver leaves no worker training and a rerun ends on exactly the
step counts of an uninterrupted run; a SIGKILL between the renames of a table swap is finished
by the next writer (or reader) of the folder.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import textwrap

import pandas as pd
import pytest

from bench.config import RunSpec
from bench.errors import UserError
from bench.registry import get_env
from bench.lock import FOLDER_LOCK, exclusive, holder_of, lock_path_for_run
from bench.tables import COMPLETE, staging_folders
from bench.train import train

from grid.helpers import (PPO_TINY, REPO, alive, bench_cmd, cells, descendants, kill_all, manifest, run_bench,
                          wait_for)

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "net_arch": [16]}
HOLDER_LINE = r"error: '{what}' is being written by another bench command \(PID {pid} on {host}, since "


def _hold_lock(lock, what="x"):
    """A separate process holding ``lock`` until killed; returns it once the lock is held."""
    code = textwrap.dedent(f"""
        import sys, time
        from bench.lock import exclusive
        with exclusive({str(lock)!r}, {what!r}):
            print("held", flush=True)
            time.sleep(120)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def _pendulum_runs(root, seeds=(0, 1)):
    for s in seeds:
        train(RunSpec(env="Pendulum-v1", algo="ppo", seed=s, timesteps=128, out=root, overrides=dict(TINY),
                      eval_freq=0, progress=False))
    return root


# --------------------------------------------------------------------- concurrent writers
def test_second_train_on_a_folder_stops_naming_the_first(tmp_path):
    """Two `bench train` on one run folder (with and without --resume): the second exits 2 at once
    with one line naming the first's PID, host and start; the first's run is whole (bug: both ran,
    monitor.csv rows ran together, one session was lost)."""
    out = tmp_path / "w"
    args = ["train", "--algo", "ppo", "--env", "Pendulum-v1", "--timesteps", "1000000", "--seed", "0",
            "--eval-freq", "1024", "--quiet", "--out", str(out), *PPO_TINY]  # stopped below
    rd = out / "Pendulum-v1" / "ppo" / "seed0"
    first = subprocess.Popen(bench_cmd(*args), cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: holder_of(lock_path_for_run(rd)), 60, "the first train to hold its lock")
        for extra in ([], ["--resume"]):
            second = run_bench(*args, *extra, timeout=60)
            assert second.returncode == 2, second.stdout + second.stderr
            lines = second.stderr.strip().splitlines()
            assert len(lines) == 1, second.stderr
            assert re.match(HOLDER_LINE.format(what=re.escape(str(rd)), pid=first.pid,
                                               host=re.escape(socket.gethostname())), lines[0]), lines[0]
        first.send_signal(signal.SIGTERM)  # the first writer, still training, stops cleanly
        stdout, stderr = first.communicate(timeout=120)
    finally:
        kill_all([first.pid])
    assert first.returncode == 143, stdout + stderr
    m = manifest(rd)
    assert m["status"] == "interrupted" and [s["status"] for s in m["sessions"]] == ["interrupted"]
    mon = pd.read_csv(rd / "monitor.csv", skiprows=1)  # one writer's rows only: whole 200-step episodes
    assert list(mon.columns) == ["r", "l", "t"] and len(mon) > 0 and (mon["l"] == 200).all()
    assert holder_of(lock_path_for_run(rd)) is None  # released: the holder record is gone
    assert not (rd / ".bench.lock").exists() and not any(p.name.endswith(".lock") for p in rd.iterdir())


@pytest.mark.parametrize("command", ["evaluate", "report", "grid-tables", "grid"])
def test_second_writer_of_a_table_or_grid_folder_stops_naming_the_holder(tmp_path, command):
    """evaluate / report / grid --tables on an output folder, and grid on a grid folder, that
    another process is writing: one error line naming it, exit 2, nothing written (bug: two
    evaluates shared the staging folder and the second deleted the first's tables)."""
    runs = _pendulum_runs(tmp_path / "runs", seeds=(0,))
    out = tmp_path / "out"
    grid_args = ["grid", "--envs", "Pendulum-v1", "--algos", "ppo", "--seeds", "0", "--timesteps", "64",
                 "--episodes", "1", "--eval-freq", "0", "--out", str(out), "--allow-dirty", *PPO_TINY]
    if command == "grid-tables":
        assert run_bench(*grid_args).returncode == 0
    argv = {"evaluate": ["evaluate", "--runs", str(runs), "--episodes", "1", "--report-dir", str(out)],
            "report": ["report", "--runs", str(runs), "--report-dir", str(out), "--reps", "50", "--quiet"],
            "grid-tables": [*grid_args, "--tables"],
            "grid": grid_args}[command]
    target = out / "tables" if command == "grid-tables" else out
    holder = _hold_lock(target / FOLDER_LOCK, "holder")
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    try:
        result = run_bench(*argv, timeout=120)
    finally:
        holder.kill()
        holder.wait()
    assert result.returncode == 2, result.stdout + result.stderr
    line, = result.stderr.strip().splitlines()
    assert re.match(HOLDER_LINE.format(what=re.escape(str(target)), pid=holder.pid,
                                       host=re.escape(socket.gethostname())), line), line
    assert line.endswith("wait for it to finish or stop it, then run this again")
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before


def test_a_dead_holders_lock_is_taken_over_with_one_warning(tmp_path, capsys):
    """flock dies with its holder; the holder record it left says who it was, in one warning line."""
    lock = tmp_path / "f" / FOLDER_LOCK
    holder = _hold_lock(lock, "f")
    with pytest.raises(UserError, match=rf"PID {holder.pid} on "):
        with exclusive(lock, "f"):
            pass
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    with exclusive(lock, "f"):
        assert holder_of(lock)["pid"] == os.getpid()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"warning: took over the lock of 'f' left by PID {holder.pid} on ")
    assert "that process is gone" in err[0]
    with exclusive(lock, "f"):  # released cleanly last time: no warning now
        pass
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------------------ killed drivers
# the killed runs' budget: both seeds must still be training past a checkpoint when the driver dies
BUDGET, EVAL_FREQ = 8192, 2048

def _wait_training(proc, out, n):
    """``n`` run folders under ``out`` with a checkpoint taken and still running."""
    def ready():
        rds = [rd for rd in cells(out) if manifest(rd).get("status") == "running"]
        return rds if len(rds) >= n and all(manifest(rd).get("checkpoint_steps", 0) > 0 for rd in rds) else None

    def safe():
        try:
            return ready()
        except (OSError, ValueError):
            return None

    return wait_for(safe, 240, f"{n} cells training past a checkpoint")


def _no_survivor(workers):
    wait_for(lambda: not any(alive(p) for p in workers), 60, "every worker to end with its driver")


def _eval_steps(rd):
    return pd.read_csv(rd / "eval.csv")["timesteps"].tolist()


def test_sigkilled_train_seeds_driver_leaves_no_worker_and_resume_is_exact(tmp_path):
    """kill -9 of `bench train --seeds 0-1 --workers 2`: its workers end with it (bug: they trained
    on with PPID 1, and --resume then ran a second writer: 4 608 steps for a 4 096 budget); the
    rerun with --resume ends on the uninterrupted run's steps and evaluation rows."""
    out = tmp_path / "runs"
    args = ["train", "--algo", "ppo", "--env", "Pendulum-v1", "--seeds", "0-1", "--workers", "2", "--timesteps",
            str(BUDGET), "--eval-freq", str(EVAL_FREQ), "--out", str(out), *PPO_TINY]
    proc = subprocess.Popen(bench_cmd(*args), cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers = []
    try:
        _wait_training(proc, out, 2)
        workers = descendants(proc.pid)
        assert len(workers) >= 2
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        _no_survivor(workers)
    finally:
        kill_all([proc.pid, *workers])
    killed = {rd.name: manifest(rd) for rd in cells(out)}
    assert any(m["status"] == "interrupted" for m in killed.values()), killed  # stopped by their SIGTERM
    again = run_bench(*args, "--resume", timeout=240)
    assert again.returncode == 0, (again.stdout + again.stderr, killed)
    base = train(RunSpec(env="Pendulum-v1", algo="ppo", seed=0, timesteps=BUDGET, out=tmp_path / "base",
                         overrides=dict(TINY), eval_freq=EVAL_FREQ, progress=False)).run_dir
    for rd in cells(out):
        m = manifest(rd)
        assert m["status"] == "complete" and m["steps_done"] == BUDGET, m
        assert _eval_steps(rd) == _eval_steps(base)  # 0, 2048, ..., 8192: no row past the budget
        assert m["sessions"][-1]["status"] == "complete" and "session" not in m


def test_sigkilled_grid_driver_then_rerun_is_exact_and_recorded(tmp_path):
    """kill -9 of `bench grid`: no worker survives; the rerun resumes the cells to their budget,
    grid.json lists every cell with every attempt of both sessions; then a `--tables` killed
    between the renames of its swap is finished by the next `--tables`."""
    out = tmp_path / "g"
    # 8 192 steps (evaluated every 2 048): long enough that both cells are still training past their
    # first checkpoint when the driver is killed, on a fast quiet machine too (at 2 048 a cell could
    # finish before the other had checkpointed, and the wait below timed out)
    args = ["grid", "--envs", "Pendulum-v1", "--algos", "ppo", "--seeds", "0-1", "--timesteps", str(BUDGET),
            "--episodes", "2", "--eval-freq", str(EVAL_FREQ), "--workers", "2", "--out", str(out), "--allow-dirty",
            *PPO_TINY]
    proc = subprocess.Popen(bench_cmd(*args), cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers = []
    try:
        _wait_training(proc, out, 2)
        workers = descendants(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        _no_survivor(workers)
    finally:
        kill_all([proc.pid, *workers])
    again = run_bench(*args, timeout=240)
    assert again.returncode == 0, again.stdout + again.stderr
    for rd in cells(out):
        m = manifest(rd)
        assert m["status"] == "complete" and m["steps_done"] == BUDGET
        n = get_env("Pendulum-v1").eval_episodes
        assert _eval_steps(rd) == [t for t in range(0, BUDGET + 1, EVAL_FREQ) for _ in range(n)]
    gm = json.loads((out / "grid.json").read_text())
    assert len(gm["sessions"]) == 2 and gm["driver"] is None
    assert set(gm["cells"]) == {"Pendulum-v1/ppo/seed0", "Pendulum-v1/ppo/seed1"}
    for entry in gm["cells"].values():
        assert entry["status"] == "complete" and entry["history"][-1]["session"] == 1
        assert entry["attempts"] == len(entry["history"])

    # SIGKILL right after the first file of a --tables swap is moved in (one cell's test episodes gone,
    # so the new set differs): a new aggregate beside the old episodes; the next --tables finishes it
    tables = out / "tables"
    (cells(out)[1] / "test_episodes.csv").unlink()
    killed = run_bench(*args, "--tables", env={"BENCH_TEST_KILL_SWAP_AFTER": "1"})
    assert killed.returncode == -signal.SIGKILL
    staging, = staging_folders(tables)
    assert (staging / COMPLETE).is_file()
    assert pd.read_csv(tables / "aggregate.csv")["n_episodes"].tolist() == [2]  # the new aggregate ...
    assert len(pd.read_csv(tables / "episodes.csv")) == 4                    # ... beside the old episodes
    ok = run_bench(*args, "--tables")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert staging_folders(tables) == []
    episodes, agg = pd.read_csv(tables / "episodes.csv"), pd.read_csv(tables / "aggregate.csv")
    assert len(episodes) == 2 and agg["n_episodes"].tolist() == [2]  # one set: 2 episodes of 1 cell
    assert len(pd.read_csv(tables / "skipped.csv")) == 1
    assert sorted(json.loads((tables / ".evaluate-files.json").read_text())) == sorted(
        p.name for p in tables.iterdir() if not p.name.startswith("."))


def test_evaluate_swap_killed_between_renames_is_finished_by_report(tmp_path):
    """SIGKILL between the renames of `bench evaluate`'s swap leaves new episodes beside old tables;
    `bench report` reading that folder finishes the swap first, so every table agrees."""
    from bench.cli import main

    runs = _pendulum_runs(tmp_path / "runs")
    rep = tmp_path / "reports"
    assert run_bench("evaluate", "--runs", str(runs), "--episodes", "1", "--report-dir", str(rep), "--quiet").returncode == 0
    killed = run_bench("evaluate", "--runs", str(runs), "--episodes", "3", "--report-dir", str(rep), "--quiet",
                       env={"BENCH_TEST_KILL_SWAP_AFTER": "2"})
    assert killed.returncode == -signal.SIGKILL
    assert len(staging_folders(rep)) == 1
    assert main(["report", "--runs", str(runs), "--episodes-table", str(rep / "episodes.csv"), "--report-dir",
                 str(tmp_path / "r"), "--reps", "100", "--fast-reps", "50", "--quiet"]) == 0
    assert staging_folders(rep) == []
    episodes, agg = pd.read_csv(rep / "episodes.csv"), pd.read_csv(rep / "aggregate.csv")
    assert len(episodes) == 6 and agg["n_episodes"].tolist() == [6]
    files = json.loads((rep / ".evaluate-files.json").read_text())
    assert all((rep / n).is_file() for n in files) and "episodes.csv" in files
    report = json.loads((tmp_path / "r" / ".report-files.json").read_text())  # the report's own set, swapped in
    assert {"report.md", "report.html", "tables"} <= set(report) and all((tmp_path / "r" / n).exists() for n in report)
    assert staging_folders(tmp_path / "r") == []


def test_sigkilled_evaluate_leaves_no_worker(tmp_path):
    """`bench evaluate --workers 2`'s pool workers end with a SIGKILLed driver (they waited on
    their task queue forever, orphaned)."""
    from grid.helpers import children

    runs = _pendulum_runs(tmp_path / "runs")
    proc = subprocess.Popen(bench_cmd("evaluate", "--runs", str(runs), "--episodes", "5000", "--workers", "2",
                                      "--out", str(tmp_path / "rep"), "--quiet"),
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers = []
    try:
        workers = wait_for(lambda: [p for p in children(proc.pid) if "spawn_main" in _cmd(p)] or None, 120,
                           "the evaluation workers")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        _no_survivor(workers)
    finally:
        kill_all([proc.pid, *workers])
    assert not (tmp_path / "rep" / "episodes.csv").exists() and staging_folders(tmp_path / "rep") == []


def _cmd(pid):
    from grid.helpers import cmdline

    return cmdline(pid)
