"""Faults and bad input at the command line (issue 31's sweep): abbreviated flags, budgets past any
machine, `bench perf`'s checks before any measurement, and a full disk as one line with nothing
already written lost."""

import errno
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from bench.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]


def _one_error_line(capsys):
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    return lines[0]


class _Ran(Exception):
    """Raised by a stand-in for the work a check should have stopped."""


def _forbid(monkeypatch, target: str):
    def ran(*args, **kwargs):
        raise _Ran(target)

    monkeypatch.setattr(target, ran)


# ---------------------------------------------------------------------------- abbreviations
def test_an_abbreviated_flag_is_refused_not_taken_for_the_long_one(tmp_path, capsys, monkeypatch):
    """`--timestep 5` used to train 5 steps (argparse took it for --timesteps): now an error line."""
    _forbid(monkeypatch, "bench.train.train")
    with pytest.raises(SystemExit) as exc:
        main(["train", "--env", "Pendulum-v1", "--algo", "a2c", "--timesteps", "512", "--timestep", "5",
              "--out", str(tmp_path / "r")])
    assert exc.value.code == 2
    assert "unrecognized arguments: --timestep 5" in _one_error_line(capsys)
    with pytest.raises(SystemExit):
        main(["evaluate", "--runs", str(tmp_path), "--episode", "3"])
    assert "unrecognized arguments: --episode 3" in _one_error_line(capsys)
    parser = build_parser()
    assert parser.allow_abbrev is False
    assert {name: p.allow_abbrev for name, p in parser.commands.items()} == {name: False for name in parser.commands}


# ---------------------------------------------------------------------------------- budgets
@pytest.mark.parametrize("argv, forbidden, message", [
    (["train", "--env", "Pendulum-v1", "--algo", "a2c", "--timesteps", "99999999999999999999999"], "bench.train.train",
     "error: --timesteps 99999999999999999999999 is past any machine's budget (at most 1,000,000,000,000); "
     "pass a smaller --timesteps"),
    (["evaluate", "--runs", "RUNS", "--episodes", "100000000000"], "bench.evaluate.evaluate_runs",
     "error: --episodes 100000000000 is past any machine's budget (at most 10,000,000); pass a smaller --episodes"),
    (["grid", "--timesteps", "10000000000000"], "bench.grid.run.run_grid",
     "error: --timesteps 10000000000000 is past any machine's budget"),
])
def test_a_budget_past_any_machine_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch, argv, forbidden,
                                                                   message):
    _forbid(monkeypatch, forbidden)
    argv = [str(tmp_path / "runs") if a == "RUNS" else a for a in argv]
    out_flag = "--report-dir" if argv[0] == "evaluate" else "--out"  # where each command writes
    assert main([*argv, out_flag, str(tmp_path / "out")]) == 2
    assert _one_error_line(capsys).startswith(message)
    assert not (tmp_path / "out").exists()


def test_the_budget_limits_are_a_table_and_their_edge_is_allowed():
    from bench.config import BUDGET_LIMITS, MAX_STEPS, check_budget
    from bench.errors import UserError

    assert BUDGET_LIMITS["timesteps"] == MAX_STEPS == 10**12
    check_budget("timesteps", MAX_STEPS)  # the limit itself is allowed
    check_budget("seed", 10**30)  # not a budget: left to the command
    with pytest.raises(UserError, match="final_timesteps 1000000000001 is past"):
        check_budget("final_timesteps", MAX_STEPS + 1)


# ------------------------------------------------------------------------------- bench perf
PROC = pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc (a folder no one can write)")


@pytest.mark.parametrize("args, message", [
    (["--env", "Hoper-v5"], "unknown environment 'Hoper-v5': did you mean Hopper-v5"),
    (["--algos", "ppo,ppx"], "unknown algorithm 'ppx'"),
    (["--scaling-algo", "nope"], "unknown algorithm 'nope'"),
    (["--algos", "cto-rl"], "algorithm 'cto-rl' runs only on"),
    (["--steps", "ppo=-5"], "--steps ppo=-5: steps must be at least 1"),
    (["--steps", "ppo"], "--steps must look like ppo=20000,sac=3000, got 'ppo'"),
    (["--steps", "ppo=99999999999999"], "--timesteps 99999999999999 is past any machine's budget"),
    (["--repeats", "0"], "--repeats must be at least 1, got 0"),
    (["--workers", "0"], "--workers must be at least 1, got 0 (1: no scaling test)"),
    (["--scaling-steps", "0"], "--scaling-steps must be at least 1, got 0"),
    (["--out", "FILE/perf.json"], "cannot write to output folder"),
    (["--out", "TMP"], "is a folder; name the JSON file to write"),
    pytest.param(["--out", "/proc/perf.json"], "cannot write to output folder '/proc'", marks=PROC),
])
def test_perf_checks_every_input_before_measuring(tmp_path, capsys, monkeypatch, args, message):
    calls = []
    monkeypatch.setattr("bench.perf.overhead", lambda *a: calls.append(("overhead", a)))
    monkeypatch.setattr("bench.perf.scaling", lambda *a: calls.append(("scaling", a)))
    (tmp_path / "file").write_text("x")
    args = [str(tmp_path / "file/perf.json") if a == "FILE/perf.json" else str(tmp_path) if a == "TMP" else a
            for a in args]
    assert main(["perf", *args]) == 2
    assert message in _one_error_line(capsys)
    assert calls == []  # nothing measured


def test_perf_with_good_input_measures_and_writes_its_json(tmp_path, capsys, monkeypatch):
    def overhead(algo, env, steps, repeats):
        return {"algo": algo, "env": env, "steps": steps, "repeats": repeats, "bare_sps": 2.0, "bench_sps": 1.0,
                "ratio": 0.5}

    monkeypatch.setattr("bench.perf.overhead", overhead)
    out = tmp_path / "new/perf.json"
    assert main(["perf", "--env", "Pendulum-v1", "--algos", "PPO,a2c", "--steps", "ppo=64", "--repeats", "1",
                 "--workers", "1", "--out", str(out)]) == 0
    got = json.loads(out.read_text())
    assert [(r["algo"], r["steps"]) for r in got["overhead"]] == [("ppo", 64), ("a2c", 5000)]
    assert got["scaling"] is None


# ------------------------------------------------------------------------------- disk full
def test_a_full_disk_anywhere_in_a_command_is_one_line_and_exit_1(capsys, monkeypatch):
    def full(args):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "r/eval.csv")

    monkeypatch.setattr("bench.commands.list.run", full)
    assert main(["list"]) == 1
    line = _one_error_line(capsys)
    assert line.startswith(f"error: {os.strerror(errno.ENOSPC)} writing 'r/eval.csv'; free space or choose "
                           f"another --out")

    def other(args):
        raise OSError(errno.EIO, "I/O error")

    monkeypatch.setattr("bench.commands.list.run", other)
    with pytest.raises(OSError, match="I/O error"):  # any other OSError is not hidden
        main(["list"])


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MiB tmpfs (needs root; skipped elsewhere: the in-process test above covers the message)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)], capture_output=True)
    if mount.returncode:
        pytest.skip("mounting a small tmpfs needs root")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], check=True)


def _fill(disk: Path, leave: int) -> None:
    """Fill ``disk`` up to ``leave`` free bytes."""
    st = os.statvfs(disk)
    (disk / "filler").write_bytes(b"\0" * max(0, st.f_bavail * st.f_frsize - leave))


def _bench(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "bench", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=300)


TRAIN = ["train", "--env", "Pendulum-v1", "--algo", "a2c", "--eval-freq", "100", "--eval-episodes", "1",
         "--set", "net_arch=[8]", "--quiet"]


@pytest.mark.slow
def test_train_and_evaluate_on_a_full_disk_say_so_in_one_line_and_lose_nothing(tmp_path, small_disk):
    run = small_disk / "r/Pendulum-v1/a2c/seed0"
    p = _bench(*TRAIN, "--timesteps", "400", "--out", small_disk / "r")
    assert p.returncode == 0, p.stderr
    p = _bench("evaluate", "--runs", small_disk / "r", "--episodes", "2", "--report-dir", small_disk / "ev", "--quiet")
    assert p.returncode == 0, p.stderr
    before = {f: f.read_bytes() for f in [*run.rglob("*"), *(small_disk / "ev").rglob("*")] if f.is_file()}
    evals_before = pd.read_csv(run / "eval.csv")
    monitor_before = pd.read_csv(run / "monitor.csv", skiprows=1)
    _fill(small_disk, 8192)

    p = _bench(*TRAIN, "--timesteps", "1200", "--out", small_disk / "r", "--resume")
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 1 and len(lines) == 1, p.stderr[-3000:]
    # bench.train names the run folder and says the manifest is marked failed (exit 1: not bad input)
    assert lines[0].startswith("error: no space left on the device of ") and "free some space" in lines[0]
    assert "--resume" in lines[0]
    # every file written before is still whole: the manifest and tables parse, the checkpoint is a good
    # zip, eval.csv keeps its rows (later evaluations may have been added before the disk filled)
    json.loads((run / "manifest.json").read_text())
    for model in (run / "model.zip", run / "checkpoints/model.zip"):
        with zipfile.ZipFile(model) as z:
            assert z.testzip() is None
    evals = pd.read_csv(run / "eval.csv")
    pd.testing.assert_frame_equal(evals.iloc[:len(evals_before)], evals_before)
    monitor = pd.read_csv(run / "monitor.csv", skiprows=1)  # SB3 appends it: its earlier episodes stay
    pd.testing.assert_frame_equal(monitor.iloc[:len(monitor_before)], monitor_before)
    assert not [f for f in run.rglob("*") if ".tmp" in f.name]  # no half-written temporary file

    p = _bench("evaluate", "--runs", small_disk / "r", "--episodes", "20", "--report-dir", small_disk / "ev",
               "--quiet")
    lines = [x for x in p.stderr.strip().splitlines() if not x.startswith(("evaluated", "skipped"))]
    assert p.returncode == 1 and len(lines) == 1, p.stderr[-3000:]
    assert lines[0].startswith("error: no space left on the device of ") and "previous tables" in lines[0]
    for f, data in before.items():  # the previous table set is untouched
        if f.parent.name == "ev":
            assert f.read_bytes() == data, f


@pytest.mark.slow
def test_a_full_disk_in_train_seeds_workers_is_their_one_line_reason_and_exit_1(tmp_path, small_disk):
    """Each worker's one-line reason, not a type name and its repr, and one `error:` line from the driver."""
    _fill(small_disk, 4096)
    p = _bench(*TRAIN, "--timesteps", "400", "--seeds", "0-1", "--workers", "2", "--out", small_disk / "r")
    err = p.stderr.strip().splitlines()
    assert p.returncode == 1 and len(err) == 1, p.stdout[-2000:] + p.stderr[-3000:]
    assert err[0].startswith("error: seed 0: ") and "; seed 1: " in err[0], err[0]
    assert err[0].lower().count("no space left on") == 2 and "free" in err[0]
    failed = [x for x in p.stdout.splitlines() if "FAILED" in x]
    assert len(failed) == 4 and all(x.split("FAILED ", 1)[1].startswith("error: ") for x in failed), p.stdout
    assert "Traceback" not in p.stdout + p.stderr and "OSError" not in p.stdout + p.stderr
