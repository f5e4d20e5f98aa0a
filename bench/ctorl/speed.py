"""Forward speed to success: CTO reference trajectories against trained policies (paper 000's
"2-3x faster than the original trajectories").

Speed = forward distance of the trunk from the episode's start to its first success, divided by
the time to that success (steps x dt). For a reference: stage k's ``(x[F] - x[0]) / (F dt)``,
F = first_success_step + 1. For a policy: the same from its test episodes (deterministic, the
algorithm's own wrapper rebuilt from the manifest, block at each height, ``x ~ U[0, 10]`` sampled
by the env from the episode seed); episodes without success have no speed (NaN) and are counted.

``python -m bench.ctorl.speed --runs DIR [--heights 0:0.4:0.05] [--episodes 10] --out DIR``
writes ``speed_episodes.csv`` (one row per episode), ``speed.{csv,md}`` (per env, algo, height:
success rate and mean speed of the successful episodes, beside the reference's speed and the
ratio) and ``reference_speed.csv``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from bench.paths import shown_path

SEED_BASE = 2_000_000  # not the evaluate test seeds: a separate sample


def reference_speeds(buffer) -> "Any":
    """One row per stage: height, steps and time to the first success, distance, speed."""
    import pandas as pd

    dt = float(buffer.manifest["dt"])
    rows = []
    for k in range(len(buffer)):
        fs = int(buffer.arrays["first_success_step"][k])
        if fs < 0:
            rows.append({"stage": k, "height": float(buffer.heights[k]), "steps": np.nan, "time_s": np.nan,
                         "distance_m": np.nan, "speed": np.nan})
            continue
        F = fs + 1
        d = float(buffer.arrays["qpos"][k, F, 0] - buffer.arrays["qpos"][k, 0, 0])
        rows.append({"stage": k, "height": float(buffer.heights[k]), "steps": F, "time_s": F * dt,
                     "distance_m": d, "speed": d / (F * dt)})
    return pd.DataFrame(rows)


def policy_speeds(run_dir: Path, heights: list[float], episodes: int, seed_base: int = SEED_BASE) -> list[dict]:
    """Test episodes of one run: time and distance to the first success at each height."""
    from bench.evaluate import load_run
    from bench.registry import get_algo, get_env
    from bench.rollout import rollout

    run = load_run(Path(run_dir))
    m = run.manifest
    entry = get_env(m["env"])
    env = get_algo(m["algo"]).wrap_env(entry.make(), m.get("hyperparams") or {}, entry, training=False)
    dt = float(env.unwrapped.dt)
    rows = []
    try:
        for h in heights:
            for i in range(episodes):
                first: list[tuple[int, dict]] = []  # the first step that reports success, and its info

                def on_step(t: int, info: dict) -> None:
                    if not first and info.get("is_success"):
                        first.append((t, info))

                ep = rollout(run.model, env, seed_base + i, {"height": float(h)}, normalize=run.normalize,
                             on_step=on_step)
                info, when, dist = ep.info, None, None
                if first:
                    t, hit = first[0]
                    when, dist = t * dt, float(hit[entry.distance_key]) - float(ep.reset_info[entry.distance_key])
                rows.append({"env": m["env"], "algo": m["algo"], "seed": m["seed"], "run_dir": shown_path(run_dir),
                             "height": float(h), "x": float(info["x"]), "episode": i,
                             "is_success": when is not None, "time_to_success_s": when if when else np.nan,
                             "distance_to_success_m": dist if when else np.nan,
                             "speed": dist / when if when else np.nan})
    finally:
        env.close()
    return rows


def summary(episodes, refs: dict[str, Any]):
    """Per env, algo, height: episodes, success rate, mean speed of successes, reference speed, ratio."""
    import pandas as pd

    g = episodes.groupby(["env", "algo", "height"], as_index=False).agg(
        episodes=("is_success", "size"), success_rate=("is_success", "mean"), speed=("speed", "mean"))
    ref = []
    for _, r in g.iterrows():
        table = refs.get(r["env"])
        if table is None:
            ref.append(np.nan)
            continue
        k = int(np.flatnonzero(table["height"].to_numpy() >= r["height"] - 1e-9)[0]) \
            if (table["height"] >= r["height"] - 1e-9).any() else len(table) - 1
        ref.append(float(table["speed"].iloc[k]))
    g["reference_speed"] = ref
    g["ratio"] = g["speed"] / g["reference_speed"]
    return pd.DataFrame(g)


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    from bench.ctorl import default_buffer, load_for_env
    from bench.runfolder import find_runs
    from bench.sweep import parse_sweep
    from bench.io import atomic_write_csv, atomic_write_text, ensure_writable_dir

    ap = argparse.ArgumentParser(prog="python -m bench.ctorl.speed", description=__doc__.splitlines()[0],
                                 allow_abbrev=False)
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--heights", default="0:0.4:0.05", help="start:stop:step or a list (default 0:0.4:0.05)")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    heights = parse_sweep(f"height={a.heights}")[1]
    ensure_writable_dir(a.out)
    rows = []
    for rd in find_runs(a.runs):
        rows += policy_speeds(rd, heights, a.episodes)
        print(f"measured {rd}", flush=True)
    eps = pd.DataFrame(rows)
    refs = {}
    for env_id in sorted(set(eps["env"])) if len(eps) else []:
        refs[env_id] = reference_speeds(load_for_env({"buffer": str(default_buffer(env_id))}, env_id))
    ref_all = pd.concat([t.assign(env=e) for e, t in refs.items()]) if refs else pd.DataFrame()
    atomic_write_csv(a.out / "speed_episodes.csv", eps)
    atomic_write_csv(a.out / "reference_speed.csv", ref_all)
    if len(eps):
        s = summary(eps, refs)
        atomic_write_csv(a.out / "speed.csv", s)
        atomic_write_text(a.out / "speed.md", s.to_markdown(index=False, floatfmt=".3f") + "\n")
        print(s.to_markdown(index=False, floatfmt=".3f"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
