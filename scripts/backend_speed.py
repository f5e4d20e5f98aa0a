"""SB3 vs SBX on one cell, ABBA: ``python scripts/backend_speed.py --tmp DIR`` (docs/usage.md, "Backends").

Four ``bench train`` processes run one after another in the order sb3, sbx, sbx, sb3 (ABBA, so a
drift of the machine's load falls on both backends alike), each into a fresh folder under
``--tmp``, with the same env, algorithm, preset, ``--set`` overrides and seed, no periodic
evaluation, one torch thread and one XLA thread (``bench.backend``).  Printed per run: the
manifest's ``steps_per_s`` (the training loop: env steps and updates), the wall time of the whole
process (imports, JAX compilation and start-up included) and ``uptime``'s load average before it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tmp", type=Path, required=True, help="folder for the four run folders (removed by you)")
    ap.add_argument("--env", default="Hopper-v5")
    ap.add_argument("--algo", default="sac")
    ap.add_argument("--timesteps", type=int, default=4000)
    ap.add_argument("--preset", default="tuned")
    ap.add_argument("--set", action="append", default=["learning_starts=1000"], metavar="KEY=VALUE",
                    help="overrides for both backends (default learning_starts=1000: the tuned 10 000 would "
                         "leave a 4 000-step run without a gradient step)")
    args = ap.parse_args()
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    rows = []
    for i, backend in enumerate(("sb3", "sbx", "sbx", "sb3")):
        out = args.tmp / f"{i}-{backend}"
        cmd = [sys.executable, "-m", "bench", "train", "--algo", args.algo, "--env", args.env, "--backend", backend,
               "--timesteps", str(args.timesteps), "--preset", args.preset, "--eval-freq", "0", "--threads", "1",
               "--out", str(out), "--quiet", *[f"--set={s}" for s in args.set]]
        load = "{:.2f}".format(os.getloadavg()[0])
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        m = json.loads((out / args.env / args.algo / "seed0" / "manifest.json").read_text())
        rows.append((i + 1, backend, m["steps_done"], m["steps_per_s"], m["steps_done"] / wall, wall, load))
        print(f"run {i + 1} {backend}: {m['steps_per_s']} steps/s in training, {wall:.1f} s whole process "
              f"({m['steps_done'] / wall:.1f} steps/s), load {load}", flush=True)
    print("\n| run | backend | steps | steps/s (training loop) | steps/s (whole process) | process wall (s) | load (1 min) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]:.1f} | {r[4]:.1f} | {r[5]:.1f} | {r[6]} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
