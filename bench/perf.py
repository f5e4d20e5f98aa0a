"""Overhead and scaling measurements (``bench perf``).

1. **Overhead**: ``bench train`` (preset ``sb3`` = plain class defaults, periodic
   evaluation off, checkpoints and manifest on, as a user runs it) against a bare
   SB3 script (``Algo("MlpPolicy", DummyVecEnv([Monitor(gym.make(env))])).learn(T)``),
   each in a fresh subprocess with one torch thread, in ABBA order so that
   drifts in machine load and order effects hit both.  Timing covers env and model creation,
   learning and saving (the bare script saves its model too); library imports
   happen before the clock starts in both.
2. **Scaling**: seeds per hour with 1 worker vs W workers (``bench train --seeds``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BARE_SCRIPT = """
import json, sys, time
import torch
torch.set_num_threads(1)
import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv
from bench.registry import get_algo
algo, env_id, steps, seed, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
cls = get_algo(algo).load_class()  # the registry's class: plain SB3 / sb3-contrib for the SB3 algorithms
t0 = time.perf_counter()
env = DummyVecEnv([lambda: Monitor(gym.make(env_id))])
model = cls("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
model.learn(steps)
model.save(out + "/model.zip")
elapsed = time.perf_counter() - t0
print(json.dumps({"steps": int(model.num_timesteps), "elapsed": elapsed}))
"""

BENCH_SCRIPT = """
import json, sys, time
from pathlib import Path
import torch
torch.set_num_threads(1)
import gymnasium, pandas
import stable_baselines3.common.evaluation, stable_baselines3.common.monitor, stable_baselines3.common.vec_env
from bench.config import RunSpec
from bench.registry import get_algo
from bench.train import train
algo, env_id, steps, seed, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
get_algo(algo).load_class()  # imported before the clock starts, as the bare script imports its classes
t0 = time.perf_counter()
r = train(RunSpec(env=env_id, algo=algo, seed=seed, timesteps=steps, preset="sb3", out=Path(out),
                  eval_freq=0, progress=False, torch_threads=1))
elapsed = time.perf_counter() - t0
print(json.dumps({"steps": int(r.manifest["steps_done"]), "elapsed": elapsed}))
"""


def _run(script: str, algo: str, env: str, steps: int, seed: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        env_vars = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        import os

        proc = subprocess.run([sys.executable, "-c", script, algo, env, str(steps), str(seed), tmp],
                              capture_output=True, text=True, env={**os.environ, **env_vars})
        if proc.returncode != 0:
            raise RuntimeError(f"perf subprocess failed: {proc.stderr.strip().splitlines()[-1:]}")
        return json.loads(proc.stdout.strip().splitlines()[-1])


def overhead(algo: str, env: str, steps: int, repeats: int = 2) -> dict:
    """Steps per second of bench train vs bare SB3, ``repeats`` runs each.

    Runs go in ABBA order (bare, bench, bench, bare, ...) so that neither side is
    always first; the ratio is the ratio of the mean rates.
    """
    bare, ours = [], []
    for i in range(repeats):
        order = ("bare", "bench") if i % 2 == 0 else ("bench", "bare")
        for which in order:
            r = _run(BARE_SCRIPT if which == "bare" else BENCH_SCRIPT, algo, env, steps, i)
            (bare if which == "bare" else ours).append(r["steps"] / r["elapsed"])
    bare_sps, bench_sps = sum(bare) / len(bare), sum(ours) / len(ours)
    return {"algo": algo, "env": env, "steps": steps, "repeats": repeats, "bare_sps": round(bare_sps, 1),
            "bench_sps": round(bench_sps, 1), "ratio": round(bench_sps / bare_sps, 3),
            "bare_runs": [round(x, 1) for x in bare], "bench_runs": [round(x, 1) for x in ours]}


def scaling(algo: str, env: str, steps: int, workers: int = 2) -> dict:
    """Seeds per hour: ``workers`` seeds on 1 worker (one after another) vs on ``workers``."""
    from bench.config import RunSpec
    from bench.grid.pool import train_specs

    out = {}
    for w in (1, workers):
        with tempfile.TemporaryDirectory() as tmp:
            specs = [RunSpec(env=env, algo=algo, seed=s, timesteps=steps, preset="sb3", out=Path(tmp),
                             eval_freq=0, progress=False) for s in range(workers)]
            t0 = time.perf_counter()
            results = train_specs(specs, w) if w > 1 else [_run(BENCH_SCRIPT, algo, env, steps, s)
                                                           for s in range(workers)]
            elapsed = time.perf_counter() - t0
            if w > 1 and any(r[3] for r in results):
                raise RuntimeError(f"scaling run failed: {[r[3] for r in results if r[3]]}")
            out[w] = workers / elapsed * 3600
    return {"algo": algo, "env": env, "steps": steps, "workers": workers,
            "seeds_per_hour_1": round(out[1], 1), f"seeds_per_hour_{workers}": round(out[workers], 1),
            "speedup": round(out[workers] / out[1], 3)}
