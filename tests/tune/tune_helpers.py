"""Helpers for the bench tune tests: tiny budgets, tmp_path only."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


REPO = Path(__file__).resolve().parents[2]

# tiny networks and rollouts so a trial takes a second or two
SMALL = {
    "vpg": ["n_steps=200", "vf_iters=2"],
    "trpo": ["n_steps=200", "batch_size=50"],
    "ppo": ["n_steps=200", "batch_size=50", "n_epochs=1"],
    "a2c": ["n_steps=8"],
    "sac": ["learning_starts=50", "batch_size=32", "buffer_size=2000"],
    "td3": ["learning_starts=50", "batch_size=32", "buffer_size=2000"],
    "tqc": ["learning_starts=50", "batch_size=32", "buffer_size=2000"],
    "crossq": ["learning_starts=50", "batch_size=32", "buffer_size=2000"],
    "ppo-lstm": ["n_steps=200", "batch_size=50", "n_epochs=1"],
}


def tune_args(tmp_path: Path, algo: str = "ppo", trials: int = 2, timesteps: int = 400, *extra: str,
              storage: str | None = None, eval_freq: int = 200) -> list[str]:
    args = ["tune", "--algo", algo, "--env", "Pendulum-v1", "--trials", str(trials), "--timesteps", str(timesteps),
            "--storage", storage or str(tmp_path / "s.journal"), "--out", str(tmp_path / "results"),
            "--report-dir", str(tmp_path / "reports"), "--eval-freq", str(eval_freq), "--eval-episodes", "1",
            "--set", "net_arch=[8]"]
    for s in SMALL[algo]:
        args += ["--set", s]
    return args + list(extra)


def bench_cmd(args: list[str]) -> list[str]:
    return [sys.executable, "-m", "bench", *args]


def run_bench(args: list[str], timeout: int = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    return subprocess.run(bench_cmd(args), cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout)


def unique_name(request) -> str:
    import uuid

    return f"{request.node.name[:40]}-{uuid.uuid4().hex[:8]}"
