"""How closely trained policies follow the CTO reference (the ablation's diagnosis check).

For every run folder under --runs: deterministic episodes in the cto-rl imitation wrapper with
``training=False`` (so no RSI: every episode starts from the env's own reset, as in evaluation)
at each height; per episode the mean ``r_imi`` and its five kernel terms over the steps while the
clock runs inside the reference (``imitating``), and over the waiting steps. The kernels are
always motion_imitation's default scales (bench.ctorl.HYPERPARAMS), whatever the run trained
with, so the numbers compare across variants (the wide-kernel run is scored on the narrow
kernels too); ``residual`` is kept as the run trained it (it changes the actions). A ``ppo`` run
(55 inputs) is scored by wrapping its env the same way and feeding the policy the first 55
inputs: the level a policy that never imitated reaches.

Usage (from a checkout of the suite, its root on PYTHONPATH):
  python scripts/cto-rl/track.py --runs DIR [--heights 0,0.1,0.2,0.3] [--episodes 10] --out DIR
writes track_episodes.csv and track.{csv,md} (per run: mean over episodes).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

SEED_BASE = 3_000_000  # neither the evaluate (1 000 000) nor the speed (2 000 000) seeds
TERMS = ("r_pose", "r_vel", "r_ee", "r_root_pose", "r_root_vel")


def run_rows(run_dir: Path, heights: list[float], episodes: int) -> list[dict]:
    from bench.ctorl import HYPERPARAMS, wrap_env
    from bench.evaluate import load_run
    from bench.registry import get_env

    run = load_run(run_dir)
    m = run.manifest
    entry = get_env(m["env"])
    hp = {k: spec[1] for k, spec in HYPERPARAMS.items()}
    if m["algo"] == "cto-rl":
        trained = m.get("hyperparams") or {}
        # the clock changes the policy's inputs (phase, next target), so it is kept as trained
        hp.update({k: trained[k] for k in ("buffer", "w_imi", "start_tol", "residual", "clock") if k in trained})
    env = wrap_env(entry.make(), hp, entry, training=False)
    n_obs = int(np.prod(run.model.observation_space.shape))
    label = run_dir.parents[2].name if run_dir.parents[2].name not in ("campaign",) else "campaign"
    rows = []
    try:
        for h in heights:
            for i in range(episodes):
                obs, info = env.reset(seed=SEED_BASE + i, options={"height": float(h)})
                done, imi, wait, success = False, [], [], False
                while not done:
                    action, _ = run.model.predict(run.normalize(obs[:n_obs]), deterministic=True)
                    obs, _r, terminated, truncated, info = env.step(action)
                    terms = [info["r_imi"]] + [info[k] for k in TERMS]
                    if info["imitating"]:
                        imi.append(terms)
                    elif info["ref_clock"] < 0:
                        wait.append(terms)
                    success = success or bool(info.get("is_success"))
                    done = terminated or truncated
                row = {"variant": label, "env": m["env"], "algo": m["algo"], "run_dir": str(run_dir),
                       "steps_done": m.get("steps_done"), "height": float(h), "episode": i,
                       "is_success": success, "started": bool(imi), "imitating_steps": len(imi),
                       "waiting_steps": len(wait),
                       "r_imi_waiting": float(np.mean([t[0] for t in wait])) if wait else np.nan}
                mean = np.mean(imi, axis=0) if imi else np.full(1 + len(TERMS), np.nan)
                row["r_imi_imitating"] = float(mean[0])
                row.update({f"{k}_imitating": float(v) for k, v in zip(TERMS, mean[1:])})
                rows.append(row)
    finally:
        env.close()
    return rows


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    from bench.evaluate import find_runs

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--heights", default="0,0.1,0.2,0.3")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    heights = [float(x) for x in a.heights.split(",")]
    rows = []
    for rd in find_runs(a.runs):
        rows += run_rows(rd, heights, a.episodes)
        print(f"tracked {rd}", flush=True)
    eps = pd.DataFrame(rows)
    a.out.mkdir(parents=True, exist_ok=True)
    eps.to_csv(a.out / "track_episodes.csv", index=False)
    cols = ["r_imi_waiting", "r_imi_imitating"] + [f"{k}_imitating" for k in TERMS]
    g = eps.groupby(["variant", "env", "algo", "steps_done"], as_index=False).agg(
        episodes=("episode", "size"), started=("started", "mean"), success=("is_success", "mean"),
        imitating_steps=("imitating_steps", "mean"), **{c: (c, "mean") for c in cols})
    g.to_csv(a.out / "track.csv", index=False)
    (a.out / "track.md").write_text(g.to_markdown(index=False, floatfmt=".3f") + "\n")
    print(g.to_markdown(index=False, floatfmt=".3f"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
