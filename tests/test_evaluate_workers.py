"""bench evaluate --workers through the suite's one process runner (bench.procs): the same tables
byte for byte whatever the number of workers, a killed worker costs only its own run, and Ctrl-C or
SIGTERM stops the workers and leaves the previous tables as they were."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess

import pandas as pd
import pytest

from bench.cli import main
from bench.config import RunSpec
from bench.tables import staging_folders
from bench.train import train

from grid.helpers import REPO, alive, bench_cmd, children, cmdline, kill_all, wait_for


def _table_files(folder) -> dict[str, bytes]:
    """Every file of a table set (the lock files aside: they record who held them)."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file() and ".lock" not in p.name}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Three tiny Pendulum-v1 runs (gymnasium's own env: spawn workers can build it) and one broken."""
    root = tmp_path_factory.mktemp("runs") / "results"
    for algo, seed in (("a2c", 0), ("a2c", 1), ("ppo", 0)):
        train(RunSpec(env="Pendulum-v1", algo=algo, seed=seed, timesteps=64, out=root,
                      overrides={"net_arch": [8]} if algo == "a2c" else {"net_arch": [8], "n_steps": 64,
                                                                          "batch_size": 64, "n_epochs": 1},
                      eval_freq=0, progress=False))
    broken = shutil.copytree(root / "Pendulum-v1/a2c/seed1", root / "Pendulum-v1/a2c/seed2")
    (broken / "model.zip").write_bytes(b"not a zip")
    return root


@pytest.mark.slow
def test_one_and_two_workers_write_the_same_tables_byte_for_byte(runs, tmp_path, capsys):
    outs = {}
    for workers in (1, 2):
        outs[workers] = tmp_path / f"w{workers}"
        assert main(["evaluate", "--runs", str(runs), "--episodes", "2", "--report-dir", str(outs[workers]),
                     "--workers", str(workers)]) == 0
        lines = capsys.readouterr().out.splitlines()
        # one line per run, in the order the runs finished
        assert sorted(x.split(":")[0] for x in lines if x.startswith(("evaluated ", "skipped "))) == [
            "evaluated Pendulum-v1/a2c/seed0", "evaluated Pendulum-v1/a2c/seed1", "evaluated Pendulum-v1/ppo/seed0",
            "skipped Pendulum-v1/a2c/seed2"]
    one, two = _table_files(outs[1]), _table_files(outs[2])
    assert {"episodes.csv", "aggregate.csv", "skipped.csv", "test_rewards_Pendulum-v1.tex"} <= set(one)
    assert one == two
    episodes = pd.read_csv(outs[2] / "episodes.csv")
    assert len(episodes) == 3 * 2 and episodes["run_dir"].nunique() == 3
    skipped = pd.read_csv(outs[2] / "skipped.csv")
    assert skipped["run_dir"].tolist() == ["Pendulum-v1/a2c/seed2"]
    assert skipped["reason"][0].startswith("model.zip does not load")


def test_a_killed_worker_skips_only_its_own_run(tmp_path, monkeypatch, capsys):
    """(Before: a SIGKILLed worker broke the ProcessPoolExecutor and every run not yet done was skipped.)"""
    root = tmp_path / "results"
    for seed in (0, 1, 2):
        train(RunSpec(env="ToyTarget-v0", algo="ppo", seed=seed, timesteps=64, out=root,
                      overrides={"n_steps": 64, "net_arch": [8]}, eval_freq=0, progress=False))
    monkeypatch.setattr("bench.evaluate.EVALUATE_JOB", "worker_targets:dies_on_ppo_seed1")  # tests/worker_targets.py
    out = tmp_path / "ev"
    assert main(["evaluate", "--runs", str(root), "--episodes", "2", "--report-dir", str(out), "--workers", "2",
                 "--quiet"]) == 0
    episodes = pd.read_csv(out / "episodes.csv")
    assert sorted(episodes["run_dir"].unique()) == ["ToyTarget-v0/ppo/seed0", "ToyTarget-v0/ppo/seed2"]
    skipped = pd.read_csv(out / "skipped.csv")
    assert skipped.values.tolist() == [["ToyTarget-v0/ppo/seed1", f"evaluation worker died (signal {signal.SIGKILL})"]]


def _workers_of(pid):
    return [p for p in children(pid) if "spawn_main" in cmdline(p)]


def _sigint(pid) -> str:
    """How process ``pid`` takes SIGINT: "ignored", "caught" (a handler) or "default" (/proc)."""
    status = dict(line.split(":\t", 1) for line in open(f"/proc/{pid}/status").read().splitlines() if ":\t" in line)
    bit = 1 << (signal.SIGINT - 1)
    return ("ignored" if int(status["SigIgn"], 16) & bit else "caught" if int(status["SigCgt"], 16) & bit
            else "default")


def _two_workers(pid):
    workers = _workers_of(pid)
    try:
        return workers if len(workers) == 2 and all(_sigint(w) == "caught" for w in workers) else None
    except (OSError, KeyError):  # one ended meanwhile
        return None


def _as_from_a_terminal() -> None:
    """In the child before exec: SIGINT/SIGTERM at their defaults and unblocked, as a shell starts a
    command. A child inherits an ignored or blocked signal from pytest's process, which an earlier
    in-process test may have left so (CI: the Ctrl-C was ignored, 120 s timeout, or exit 1)."""
    signal.pthread_sigmask(signal.SIG_SETMASK, set())
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@pytest.mark.slow
@pytest.mark.timeout(300)
@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_an_interrupted_evaluation_stops_its_workers_and_keeps_the_previous_tables(runs, tmp_path, how):
    """Ctrl-C in a terminal reaches the whole process group, SIGTERM (kill, timeout) only the driver;
    either way one line, the driver's exit status, no worker left, the previous tables untouched.
    (Before: tracebacks of the pool's workers; a worker still starting: tests/test_procs.py.)"""
    out = tmp_path / "ev"
    assert main(["evaluate", "--runs", str(runs), "--episodes", "1", "--report-dir", str(out), "--quiet"]) == 0
    before = _table_files(out)
    proc = subprocess.Popen(bench_cmd("evaluate", "--runs", str(runs), "--episodes", "5000", "--workers", "2",
                                      "--report-dir", str(out), "--quiet"),
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_as_from_a_terminal)
    workers = []
    try:
        workers = wait_for(lambda: _two_workers(proc.pid), 120, "two evaluation workers with their SIGINT handler")
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
        wait_for(lambda: not any(alive(p) for p in workers), 60, "every worker to end with its driver")
    finally:
        kill_all([proc.pid, *workers])
    assert proc.returncode == (130 if how == "ctrl-c" else 143), err
    assert err.strip().splitlines() == ["interrupted" if how == "ctrl-c" else "interrupted (SIGTERM)"], err
    assert _table_files(out) == before and staging_folders(out) == []
