"""Laikago v0 against v1 throughput, side by side (issue 28): ``python scripts/laikago_v1_throughput.py``.

For each env id (default LaikagoJumpUp-v0 and -v1), in alternating order and ``--repeats``
times (the machine is shared, so the load drifts; alternating spreads it over both):
(1) raw ``env.step`` with uniform random actions in [-1, 1] (resetting on episode end),
(2) ``bench train`` PPO with the tuned preset (eval off, one torch thread).
Each measurement is a fresh subprocess. Both wall-clock steps/s and steps per second of the
process's own CPU time are recorded (the CPU rate is far less sensitive to other people's
jobs on the machine); the table shows the medians and the v1 / v0 ratios.
Writes ``<out>/throughput.md`` (with this command line) and ``<out>/throughput.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RAW = """
import json, resource, sys, time, warnings
warnings.filterwarnings("ignore")
import gymnasium as gym, numpy as np, envs
env = gym.make(sys.argv[1]); env.reset(seed=0); rng = np.random.default_rng(0)
n = int(sys.argv[2]); t0, c0 = time.perf_counter(), time.process_time()
for _ in range(n):
    _, _, term, trunc, _ = env.step(rng.uniform(-1.0, 1.0, 12))
    if term or trunc: env.reset()
print(json.dumps({"steps": n, "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}))
"""

TRAIN = """
import json, sys, time
from pathlib import Path
import torch
torch.set_num_threads(1)
import stable_baselines3, envs.laikago  # imported before the clock starts: not part of the rate
from bench.config import RunSpec
from bench.train import train
env_id, steps, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
spec = RunSpec(env=env_id, algo="ppo", seed=0, timesteps=steps, out=Path(out), eval_freq=0, checkpoint_freq=0,
               checkpoint_minutes=0, progress=False, torch_threads=1)
t0, c0 = time.perf_counter(), time.process_time()
r = train(spec)
print(json.dumps({"steps": int(r.manifest["steps_done"]), "wall": time.perf_counter() - t0,
                  "cpu": time.process_time() - c0}))
"""


def measure(code: str, root: Path, *args: str) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONPATH": str(root)}
    p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, cwd=root)
    if p.returncode:
        raise RuntimeError(f"measurement failed (exit {p.returncode}): {p.stderr.strip().splitlines()[-1:]}")
    r = json.loads(p.stdout.strip().splitlines()[-1])
    return {**r, "wall_sps": r["steps"] / r["wall"], "cpu_sps": r["steps"] / r["cpu"]}


def table(rows: list[dict], envs: list[str]) -> list[str]:
    """Medians per (what, env) as ``wall / CPU`` steps/s, and the last env's ratio to each other."""
    med = {(w, e, k): statistics.median(r[k] for r in rows if r["what"] == w and r["env"] == e)
           for w in ("raw", "ppo") for e in envs for k in ("wall_sps", "cpu_sps")}
    last, others = envs[-1], envs[:-1]
    out = ["| what | " + " | ".join(f"{e}: wall / CPU" for e in envs) + " | "
           + " | ".join(f"{last} / {e}: wall / CPU" for e in others) + " |",
           "|---|" + "---|" * (2 * len(envs) - 1)]
    for w, label in (("raw", "raw env.step, random actions"), ("ppo", "bench train ppo (tuned, 1 thread)")):
        cells = [f"{med[(w, e, 'wall_sps')]:.0f} / {med[(w, e, 'cpu_sps')]:.0f}" for e in envs]
        ratios = [" / ".join(f"{med[(w, last, k)] / med[(w, e, k)]:.2f}" for k in ("wall_sps", "cpu_sps"))
                  for e in others]
        out.append(f"| {label} | " + " | ".join(cells + ratios) + " |")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", default="LaikagoJumpUp-v0,LaikagoJumpUp-v1")
    ap.add_argument("--raw-steps", type=int, default=5000)
    ap.add_argument("--ppo-steps", type=int, default=16_384)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("reports/cto-rl-v2"))
    ap.add_argument("--baseline", type=Path, default=None, metavar="CHECKOUT",
                    help="also measure the first env with another checkout's code (e.g. main before v1), "
                         "column '<env> (baseline)'")
    a = ap.parse_args(argv)
    variants = [(e, e, ROOT) for e in a.envs.split(",")]
    if a.baseline:
        variants.insert(0, (f"{variants[0][1]} (baseline)", variants[0][1], a.baseline.resolve()))
    envs = [label for label, _e, _r in variants]
    rows = []
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(a.repeats):
            for k, (label, e, root) in enumerate(variants if rep % 2 == 0 else variants[::-1]):
                for what in ("raw", "ppo"):
                    r = (measure(RAW, root, e, str(a.raw_steps)) if what == "raw"
                         else measure(TRAIN, root, e, str(a.ppo_steps), f"{tmp}/{k}-{rep}"))
                    r = {"what": what, "env": label, "repeat": rep, **r, "loadavg": round(os.getloadavg()[0], 2),
                         "time": time.strftime("%H:%M:%S", time.gmtime())}
                    rows.append(r)
                    print(json.dumps(r), flush=True)
    loads = [r["loadavg"] for r in rows]
    args = [x if not Path(x).is_absolute() else "<" + Path(x).name + ">" for x in (argv or sys.argv[1:])]
    cmd = "python " + " ".join(shlex.quote(x) for x in ["scripts/laikago_v1_throughput.py", *args])
    lines = [
        "# Laikago v0 vs v1 throughput (issue 28)", "",
        f"`{cmd}` ({started}; {len(rows)} measurements, medians of {a.repeats} each, env order alternating;",
        f"1-minute load average {min(loads):.1f}-{max(loads):.1f} on the 2 shared cores). Steps/s of the wall clock",
        "and per second of the measuring process's own CPU time (less sensitive to the other jobs);",
        f"raw: {a.raw_steps} `env.step` calls with uniform random actions; ppo: `bench train` of {a.ppo_steps}",
        "steps, tuned preset (16 envs x 256 steps, 5 epochs, 128x128), eval off, one torch thread.",
        "PPO's rate excludes importing torch / SB3 / the env (done before the clock starts).",
        "`(baseline)`: the same env id measured with the code of the checkout given by `--baseline`.",
        "Raw JSON lines: `throughput.jsonl` beside this file.", "",
        *table(rows, envs), "",
    ]
    from bench.io import atomic_write_text

    a.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(a.out / "throughput.jsonl", "".join(json.dumps(r) + "\n" for r in rows))
    atomic_write_text(a.out / "throughput.md", "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
