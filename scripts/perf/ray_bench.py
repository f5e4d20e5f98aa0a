"""Ray engine vs local engine on the same 4-cell grid, and 2 vs 1 Ray worker CPUs.

Timing harness (not a command users run, so not in the package). Each measurement is the
wall time of one `bench grid` command in a fresh folder, imports and Ray connection included.
Order: local, ray(2 CPUs), ray(2 CPUs), local (ABBA), then ray(1 CPU) on a 1-CPU head.
Writes reports/perf/ray.json (ray.md is written by hand from it).  Run from the repository root:
    python scripts/perf/ray_bench.py [--timesteps 8192]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPORT = Path(__file__).resolve().parents[2] / "reports" / "perf"  # where ray.json goes


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_head(cpus: int, tmp: Path):
    port = free_port()
    proc = subprocess.Popen(["ray", "start", "--head", "--block", "--num-cpus", str(cpus), "--port", str(port),
                             "--node-ip-address", "127.0.0.1", "--include-dashboard=false",
                             "--disable-usage-stats", f"--temp-dir={tmp}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    for _ in range(180):
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.5)
    time.sleep(3)
    return proc, f"127.0.0.1:{port}"


def stop_head(proc) -> None:
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
    time.sleep(2)


def run_grid(grid_args: list[str], out: Path, *extra: str) -> float:
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "bench", "grid", *grid_args, "--out", str(out), "--quiet",
                          "--allow-dirty", *extra], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"bench grid failed: {res.stderr[-2000:]}")
    return round(wall, 2)


def loadavg() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--timesteps", type=int, default=8192)
    args = ap.parse_args()
    grid = ["--envs", "Hopper-v5", "--algos", "ppo", "--seeds", "0-3", "--timesteps", str(args.timesteps),
            "--episodes", "2", "--eval-freq", "0"]
    tmp = Path(tempfile.mkdtemp(prefix="ray-bench-"))
    rows = []
    try:
        head2, addr2 = start_head(2, tmp / "r2")
        for label in ("local", "ray2", "ray2", "local"):
            before = loadavg()
            extra = ("--workers", "2") if label == "local" else ("--engine", "ray", "--address", addr2)
            wall = run_grid(grid, tmp / label, *extra)
            rows.append({"run": label, "wall_s": wall, "load_before": before, "load_after": loadavg()})
            print(rows[-1], flush=True)
        stop_head(head2)
        head1, addr1 = start_head(1, tmp / "r1")
        before = loadavg()
        wall = run_grid(grid, tmp / "ray1", "--engine", "ray", "--address", addr1)
        rows.append({"run": "ray1", "wall_s": wall, "load_before": before, "load_after": loadavg()})
        print(rows[-1], flush=True)
        stop_head(head1)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    def mean(label):
        vals = [r["wall_s"] for r in rows if r["run"] == label]
        return sum(vals) / len(vals)

    result = {"grid": "Hopper-v5 x ppo (tuned) x seeds 0-3", "timesteps": args.timesteps, "test_episodes": 2,
              "cpu_count": os.cpu_count(), "runs": rows,
              "ray2_over_local": round(mean("ray2") / mean("local"), 3),
              "ray1_over_ray2_speedup": round(mean("ray1") / mean("ray2"), 3)}
    (REPORT / "ray.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
