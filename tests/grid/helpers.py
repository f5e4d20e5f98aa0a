"""Shared by the grid tests: run the CLI in a subprocess, find and kill its worker processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# a tiny PPO cell on Pendulum-v1 (a Gymnasium id every worker process knows)
PPO_TINY = ["--set", "n_steps=64", "--set", "batch_size=64", "--set", "n_epochs=1", "--set", "net_arch=[16]"]


def bench_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "bench", *args]


def run_bench(*args: str, cwd: Path = REPO, timeout: float = 300, env: dict | None = None):
    full_env = {**os.environ, "OMP_NUM_THREADS": "1", **(env or {})}
    return subprocess.run(bench_cmd(*args), cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=full_env)


def children(pid: int) -> list[int]:
    """Direct child processes of ``pid`` (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def descendants(pid: int) -> list[int]:
    """Every process below ``pid``: its children, theirs, and so on."""
    out, todo = [], [pid]
    while todo:
        kids = children(todo.pop())
        out += kids
        todo += kids
    return out


def alive(pid: int) -> bool:
    """``pid`` exists and is not a zombie (a reaped or exited process is not alive)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def kill_all(pids) -> None:
    """SIGKILL whatever of ``pids`` is still alive: a test that fails must not leave workers
    training (the bug the SIGTERM tests guard against would otherwise eat the suite's CPU)."""
    import signal

    for pid in pids:
        if alive(pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def wait_for(predicate, timeout: float, what: str, step: float = 0.2):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        value = predicate()
        if value:
            return value
        time.sleep(step)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def manifest(run_dir: Path) -> dict:
    return json.loads((Path(run_dir) / "manifest.json").read_text())


def cells(out: Path) -> list[Path]:
    return sorted(p.parent for p in Path(out).glob("*/*/seed*/manifest.json"))


def no_partial_files(out: Path) -> list[Path]:
    """Temporary files or staging folders left under ``out`` (should be none)."""
    return [p for p in Path(out).rglob("*") if ".tmp" in p.name or ".incoming." in p.name or ".old." in p.name]
