"""Several worker processes on one study (PostgreSQL, journal file) and SIGKILL mid-trial.

The PostgreSQL tests need BENCH_TEST_PG_URL (scripts/pg_test_server.sh start prints it):
they FAIL under CI=true when it is missing or unreachable and SKIP otherwise.  Each one
runs on its own freshly created database (fixture ``fresh_pg_url``), so every one of them
is a first start on an empty database, whatever the test order.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
import subprocess
import time
from pathlib import Path

import optuna
import pytest

from bench.tune.storage import open_storage
from grid.helpers import alive, descendants, kill_all, wait_for
from tune_helpers import REPO, bench_cmd, run_bench, tune_args, unique_name

pytestmark = pytest.mark.slow  # the quick check (pytest -m "not slow") leaves it out


def _study(url, name):
    return optuna.load_study(study_name=name, storage=open_storage(url, heartbeat_s=1))


def _popen(args):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    return subprocess.Popen(bench_cmd(args), cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _check_exactly(study, n):
    states = [t.state.name for t in study.trials]
    finished = [t for t in study.trials if t.state.name in ("COMPLETE", "PRUNED")]
    assert len(finished) == n, states
    dirs = [t.user_attrs["run_dir"] for t in finished]
    assert len(set(dirs)) == n  # no trial ran twice
    return finished


@pytest.mark.parametrize("backend", ["postgres", "journal"])
def test_two_worker_processes_share_one_study(tmp_path, request, backend):
    url = request.getfixturevalue("fresh_pg_url") if backend == "postgres" else str(tmp_path / "s.journal")
    name = unique_name(request)
    n = 4
    # two separate commands, as on two machines; trials of a few seconds, so that the second
    # command's start-up (imports) cannot let the first one take every trial
    args = [tune_args(tmp_path, "ppo", n, 3000, "--study-name", name, "--seed", str(seed), "--pruner", "none",
                      storage=url, eval_freq=1000) for seed in (0, 1)]
    procs = [_popen(a) for a in args]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    finished = _check_exactly(_study(url, name), n)
    pids = {t.user_attrs["pid"] for t in finished}
    assert len(pids) == 2, f"both workers should contribute: {[t.user_attrs['pid'] for t in finished]}"
    assert all("this run:" in o for o in outs)


def _open_at_once(url, barrier, results):
    barrier.wait()
    try:
        open_storage(url)
        results.put("ok")
    except BaseException as exc:  # noqa: BLE001 - reported to the test
        results.put(f"{type(exc).__name__}: {exc}")


def test_four_first_starts_on_an_empty_database_all_open_it(fresh_pg_url):
    # released by one barrier, four processes create Optuna's tables at the same instant (without
    # the schema lock, 3 of 4 died here with UniqueViolation on pg_type_typname_nsp_index)
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(4), ctx.Queue()
    procs = [ctx.Process(target=_open_at_once, args=(fresh_pg_url, barrier, results)) for _ in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=120)
    assert [results.get(timeout=5) for _ in procs] == ["ok"] * 4


def test_four_commands_started_together_on_a_fresh_database(tmp_path, request, fresh_pg_url):
    name = unique_name(request)
    n = 6
    args = [tune_args(tmp_path, "a2c", n, 200, "--study-name", name, "--seed", str(seed), "--pruner", "none",
                      storage=fresh_pg_url, eval_freq=100) for seed in range(4)]
    procs = [_popen(a) for a in args]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, outs
    assert all("this run:" in o for o in outs)
    assert not any("check that the server is running" in o for o in outs)
    study = _study(fresh_pg_url, name)
    _check_exactly(study, n)  # exactly n finished trials, none run twice
    assert [s.study_name for s in optuna.get_all_study_summaries(open_storage(fresh_pg_url))] == [name]
    # trials beyond the target that lost the race are marked, not counted, and no real trial failed
    for t in study.trials:
        assert t.state.name in ("COMPLETE", "PRUNED") or t.user_attrs.get("surplus"), (t.number, t.state)


def test_workers_flag_spawns_processes(tmp_path, capsys):
    from bench.cli import main

    assert main(tune_args(tmp_path, "a2c", 4, 300, "--workers", "2", eval_freq=100)) == 0
    assert "this run: 4 complete" in capsys.readouterr().out
    study = _study(str(tmp_path / "s.journal"), "a2c-Pendulum-v1")
    finished = _check_exactly(study, 4)
    assert len({t.user_attrs["pid"] for t in finished}) == 2


@pytest.mark.parametrize("backend", ["postgres", "journal"])
def test_sigkill_mid_trial_is_failed_and_retried(tmp_path, request, backend):
    url = request.getfixturevalue("fresh_pg_url") if backend == "postgres" else str(tmp_path / "s.journal")
    name = unique_name(request)
    n = 3
    args = tune_args(tmp_path, "ppo", n, 4000, "--study-name", name, "--heartbeat", "1", "--pruner", "none",
                     storage=url, eval_freq=400)
    victim = _popen(args)
    deadline = time.time() + 240
    running = None
    while time.time() < deadline:  # wait for one finished trial and the next one well under way
        time.sleep(0.5)
        try:
            trials = _study(url, name).trials
        except KeyError:
            continue
        done = [t for t in trials if t.state.name == "COMPLETE"]
        run = [t for t in trials if t.state.name == "RUNNING" and len(t.intermediate_values) >= 2]
        if done and run:
            running = run[0]
            break
    assert running is not None, "no trial got under way"
    completed_before = {t.number: t.value for t in _study(url, name).trials if t.state.name == "COMPLETE"}
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=30)
    assert _study(url, name).trials[running.number].state.name == "RUNNING"  # left behind by the dead worker
    if backend == "postgres":
        time.sleep(5)  # heartbeat 1 s, grace period 4 s
    proc = run_bench(args)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    study = _study(url, name)
    killed = study.trials[running.number]
    assert killed.state.name == "FAIL"
    if backend == "journal":
        assert "died mid-trial" in killed.user_attrs["fail_reason"]
        assert "its worker died; marked FAIL and re-queued" in proc.stdout
    retries = [t for t in study.trials if t.system_attrs.get("failed_trial") == running.number
               or t.user_attrs.get("retried_from") == running.number]
    assert len(retries) == 1 and retries[0].state.name == "COMPLETE"
    assert retries[0].params == killed.params  # retried with the same hyperparameters
    finished = _check_exactly(study, n)
    for number, value in completed_before.items():  # no finished trial lost
        assert study.trials[number].state.name == "COMPLETE" and study.trials[number].value == value
    assert len(finished) == n


def test_sigterm_stops_every_worker_and_seed_process(tmp_path):
    """SIGTERM to `bench tune --workers 2` stops the study like Ctrl-C: both workers and their seed
    processes end with it (before, they trained on, orphaned), the trials in flight end FAIL (so a
    rerun retries them) and every seed run is closed: interrupted (the one that was training, or
    whose worker went away), or stopped by its worker; none is left running or failed."""
    url, name = str(tmp_path / "s.journal"), "sigterm"
    args = tune_args(tmp_path, "ppo", 4, 400_000, "--study-name", name, "--workers", "2", "--seeds-per-trial", "2",
                     "--pruner", "none", storage=url, eval_freq=400)
    victim = _popen(args)

    def both_training():
        try:
            trials = _study(url, name).trials
        except KeyError:
            return None
        running = [t for t in trials if t.state.name == "RUNNING" and t.intermediate_values]
        return running if len(running) == 2 else None

    procs = []
    try:
        running = wait_for(both_training, 240, "two trials under way", step=0.5)
        procs = descendants(victim.pid)
        assert len([p for p in procs if "spawn_main" in Path(f"/proc/{p}/cmdline").read_text()]) >= 6  # 2 x (1+2)
        victim.send_signal(signal.SIGTERM)
        output, _ = victim.communicate(timeout=120)
        assert victim.returncode == 143, output
        assert output.strip().splitlines()[-1] == "interrupted (SIGTERM)", output
        wait_for(lambda: not any(alive(p) for p in procs), 30, "every worker and seed process to end")
    finally:
        kill_all([victim.pid, *procs, *descendants(victim.pid)])
    study = _study(url, name)
    for t in running:
        assert study.trials[t.number].state.name == "FAIL"
    seed_runs = sorted((tmp_path / "results").glob(f"Pendulum-v1/ppo/tune-{name}/trial*/seed*/manifest.json"))
    statuses = {str(m.relative_to(tmp_path)): json.loads(m.read_text())["status"] for m in seed_runs}
    assert len(statuses) == 4 and set(statuses.values()) <= {"interrupted", "stopped"}, statuses
    assert "interrupted" in statuses.values(), statuses


@pytest.mark.parametrize("ci, outcome, message", [
    ("true", "1 failed", "CI=true but PostgreSQL at BENCH_TEST_PG_URL is not reachable"),
    ("", "1 skipped", "PostgreSQL at BENCH_TEST_PG_URL is not reachable"),
])
def test_no_server_fails_in_ci_and_skips_elsewhere(tmp_path, ci, outcome, message):
    env = {**os.environ, "CI": ci, "BENCH_TEST_PG_URL": "postgresql://nobody@127.0.0.1:1/none",
           "PYTHONPATH": str(REPO)}
    proc = subprocess.run([__import__("sys").executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
                           str(REPO / "tests/tune/test_distributed.py"), "-k",
                           "share_one_study and postgres", "--basetemp", str(tmp_path / "t")],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert outcome in proc.stdout and message in proc.stdout, proc.stdout[-2000:]
