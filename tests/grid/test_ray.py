"""The Ray engine on a real Ray head on 127.0.0.1 (2 CPUs), one head for the module.

Skipped with its reason when ray is not importable; under CI=true a missing ray FAILS
(the test extra installs it).
"""

from __future__ import annotations

import os
import secrets
import signal
import socket
import subprocess
import sys
import time

import pandas as pd
import pytest

from .helpers import REPO, bench_cmd, cells, cmdline, manifest, no_partial_files, run_bench, wait_for

try:
    import ray  # noqa: F401
    HAVE_RAY = True
except ImportError:
    HAVE_RAY = False

if not HAVE_RAY and os.environ.get("CI", "").lower() == "true":
    pytest.fail("ray is not installed under CI=true: install the test extra (pip install -e '.[test]')",
                pytrace=False)
pytestmark = [pytest.mark.slow, pytest.mark.skipif(not HAVE_RAY, reason="ray is not installed (pip install -e '.[ray]')"),
              pytest.mark.timeout(400)]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def head(tmp_path_factory):
    """`ray start --head --num-cpus 2` on 127.0.0.1 with an authentication token (Ray >= 2.61 refuses
    to start a head without one); RAY_AUTH_TOKEN_PATH names it for every bench run of the module. Its
    whole process group is stopped at the end; a head that does not come up fails with its log."""
    port = _free_port()
    tmp = tmp_path_factory.mktemp("ray")
    token = tmp / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    log = tmp / "head.log"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RAY_AUTH_TOKEN_PATH", str(token))
        with open(log, "wb") as sink:
            proc = subprocess.Popen(["ray", "start", "--head", "--block", "--num-cpus", "2", "--port", str(port),
                                     "--node-ip-address", "127.0.0.1", "--include-dashboard=false",
                                     "--disable-usage-stats", f"--temp-dir={tmp}"],
                                    stdout=sink, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            try:
                wait_for(lambda: proc.poll() is not None or _answers(port), 90, "the Ray head")
            except AssertionError:
                raise AssertionError(f"the Ray head did not answer within 90 s:\n{log.read_text()[-3000:]}") from None
            assert proc.poll() is None, f"the Ray head exited with {proc.returncode}:\n{log.read_text()[-3000:]}"
            time.sleep(2)
            yield f"127.0.0.1:{port}"
        finally:
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)


def _answers(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=1):
            return True
    except OSError:
        return False


def _smoke(out, *extra):
    return ["grid", "--grid", "smoke", "--out", str(out), "--allow-dirty", *extra]


def _same_run_folders(a, b):
    ca, cb = cells(a), cells(b)
    assert [c.relative_to(a) for c in ca] == [c.relative_to(b) for c in cb] and len(ca) == 4
    for x, y in zip(ca, cb):
        mx, my = manifest(x), manifest(y)
        assert mx["hyperparams"] == my["hyperparams"] and mx["steps_done"] == my["steps_done"]
        pd.testing.assert_frame_equal(pd.read_csv(x / "eval.csv"), pd.read_csv(y / "eval.csv"))
        assert not (y / "checkpoints").exists() or not (x / "checkpoints").exists()


def test_ray_grid_matches_local_and_reruns_as_noop(head, tmp_path):
    ray_out, local_out = tmp_path / "ray", tmp_path / "local"
    res = run_bench(*_smoke(ray_out, "--engine", "ray", "--address", head))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "4/4 cells complete" in res.stdout
    assert all(not (c / "checkpoints").exists() and (c / "model.zip").is_file() for c in cells(ray_out))
    assert not no_partial_files(ray_out)
    loc = run_bench(*_smoke(local_out, "--workers", "2"))
    assert loc.returncode == 0, loc.stdout + loc.stderr
    _same_run_folders(local_out, ray_out)
    assert (pd.read_csv(ray_out / "tables" / "aggregate.csv")["mean"].round(6).tolist()
            == pd.read_csv(local_out / "tables" / "aggregate.csv")["mean"].round(6).tolist())
    again = run_bench(*_smoke(ray_out, "--engine", "ray", "--address", head))
    assert again.returncode == 0 and "4 complete, 0 to train, 0 to evaluate" in again.stdout


def _ray_cell_workers():
    return [int(p.name) for p in __import__("pathlib").Path("/proc").glob("[0-9]*")
            if cmdline(int(p.name)).startswith("ray::cell_task")]


def _ray_worker_training():
    """A Ray worker in the middle of training a cell: it holds the cell's monitor.csv open (in its
    scratch folder; SB3's Monitor keeps the file open while it trains). No fixed sleep: a cell that
    finished before the kill would leave no retry to test."""
    for pid in _ray_cell_workers():
        try:
            targets = [os.readlink(f"/proc/{pid}/fd/{fd}") for fd in os.listdir(f"/proc/{pid}/fd")]
        except OSError:  # the process ended meanwhile
            continue
        if any(t.endswith("monitor.csv") for t in targets):
            return pid
    return None


def test_sigkill_of_the_ray_worker_is_retried(head, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(bench_cmd(*_smoke(out, "--engine", "ray", "--address", head)), cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victim = wait_for(_ray_worker_training, 120, "a Ray worker training a cell", step=0.02)
    os.kill(victim, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stdout + stderr
    done = cells(out)
    assert len(done) == 4 and all(manifest(c)["status"] == "complete" for c in done)
    assert stdout.count(" seed0: complete") + stdout.count(" seed1: complete") == 4  # each cell once
    assert all(len(manifest(c)["sessions"]) == 1 for c in done)
    assert not no_partial_files(out)


def test_sigkill_of_the_driver_then_rerun_finishes_without_retraining(head, tmp_path):
    out = tmp_path / "out"
    args = _smoke(out, "--engine", "ray", "--address", head)
    proc = subprocess.Popen(bench_cmd(*args), cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    first = wait_for(lambda: [c for c in cells(out) if manifest(c)["status"] == "complete"], 240,
                     "a complete cell")
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    kept = {c: (c / "model.zip").stat().st_mtime_ns for c in first}
    # a kill during a result's install may leave its hidden staging folder (never a cell folder); the
    # rerun installs that cell again and removes it
    assert all(p.name.startswith(".") and ".incoming." in p.name for p in no_partial_files(out))
    again = run_bench(*args)
    assert again.returncode == 0, again.stdout + again.stderr
    assert f"{len(kept)} complete, {4 - len(kept)} to train" in again.stdout
    assert all((c / "model.zip").stat().st_mtime_ns == t for c, t in kept.items())
    assert len(cells(out)) == 4 and all(manifest(c)["status"] == "complete" for c in cells(out))
    assert not no_partial_files(out)


def test_unreachable_cluster_fails_within_seconds(tmp_path):
    t0 = time.monotonic()
    res = run_bench(*_smoke(tmp_path / "o", "--engine", "ray", "--address", f"127.0.0.1:{_free_port()}"))
    assert res.returncode == 2 and res.stderr.startswith("error: no Ray cluster answers at")
    assert time.monotonic() - t0 < 30 and not (tmp_path / "o").exists()


def test_without_ray_the_error_says_how_to_install(tmp_path, monkeypatch, capsys):
    from bench.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    assert main(_smoke(tmp_path / "o", "--engine", "ray")) == 2
    err = capsys.readouterr().err
    assert err == 'error: --engine ray needs Ray, which is not installed; install it with pip install -e ".[ray]" ' \
                  "(or pip install ray), or use --engine local\n"


@pytest.mark.skipif(not HAVE_RAY or tuple(int(x) for x in __import__("ray").__version__.split(".")[:2]) < (2, 61),
                    reason="Ray < 2.61 starts heads without token authentication")
@pytest.mark.parametrize("token", ["missing", "wrong"])
def test_a_cluster_that_wants_another_token_fails_in_one_line(head, tmp_path, token):
    path = tmp_path / "auth_token"
    if token == "wrong":
        path.write_text(secrets.token_hex(32))
    t0 = time.monotonic()
    res = run_bench(*_smoke(tmp_path / "o", "--engine", "ray", "--address", head),
                    env={"RAY_AUTH_TOKEN_PATH": str(path), "HOME": str(tmp_path)})
    assert res.returncode == 2, res.stdout + res.stderr
    [line] = res.stderr.splitlines()
    assert line.startswith(f"error: the Ray cluster at '{head}' did not accept this machine's authentication token (")
    assert line.endswith("): copy the output of `ray get-auth-token` on its head to ~/.ray/auth_token here, "
                         "or point RAY_AUTH_TOKEN_PATH at a file holding it")
    assert (str(path) in line) == (token == "missing")  # Ray names the file it could not read
    assert time.monotonic() - t0 < 60 and not (tmp_path / "o").exists()


def test_install_removes_a_killed_drivers_staging_folder(tmp_path):
    """A driver SIGKILLed mid-install leaves ``.<cell>.incoming.*``; the next install of that cell
    removes it (and an ``.old.`` one), and leaves other cells' files alone."""
    from bench.grid.ray_engine import install_folder, pack

    src = tmp_path / "src"
    src.mkdir()
    (src / "manifest.json").write_text("{}")
    dest = tmp_path / "out" / "seed1"
    stale = [tmp_path / "out" / ".seed1.incoming.abc", tmp_path / "out" / ".seed1.old.123"]
    other = tmp_path / "out" / ".seed2.incoming.xyz"
    for p in [*stale, other]:
        p.mkdir(parents=True)
        (p / "half.bin").write_bytes(b"x")
    install_folder(pack(src), dest)
    assert (dest / "manifest.json").read_text() == "{}"
    assert not any(p.exists() for p in stale) and (other / "half.bin").exists()
