"""Tracking quality of a cto-rl run at one fixed task (issue 28's imitation pilot test).

``python -m bench.ctorl.tracking --run DIR --height 0.4 --x 0 --episodes 40 --out DIR``: deterministic
episodes of the run's final model (or ``--checkpoint``: its last checkpoint, for a run still
training) in the evaluation wrapper rebuilt from the manifest (``training=False``: the env's task
and episode end, no RSI, no early termination), from the env's noisy starts (``--noise`` rad on the
joints, the env's default 0.02); ``--open-loop`` replays the stage's stored actions instead (the
baseline a policy has to beat; a residual run's wrapper adds them itself, so it gets zeros);
``--action-noise SIGMA`` adds N(0, SIGMA) to every action (seeded per episode), e.g. PPO's exploration
noise on the open-loop baseline. Per episode: success, the steps spent imitating, the mean ``r_imi``
and terms over those steps, ``tracking_failed_at`` (v2 runs: the clock at which the training
wrapper's early-termination test would have fired; -1: never), the mean forward-velocity excess
over the reference's (m/s) and the trunk's x offset from it (m) at the end, both up to that step
(over all imitated steps if it never fires). An episode is cut at its first success after the
reference's end (the env latches ``is_success``, so the rest cannot change it). Writes
``tracking.csv`` and ``summary.json`` (success rate, mean ``r_imi`` over all imitated steps).

Written by hand: the measurement is specific to this suite's wrapper; episodes use
:class:`bench.evaluate.LoadedRun` (model + VecNormalize) like ``bench evaluate``.
"""

from __future__ import annotations

import argparse
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import UserError, parser_flags

TERM_NAMES = ("r_pose", "r_vel", "r_ee", "r_root_pose", "r_root_vel")


def load(run_dir: Path, checkpoint: bool):
    """A :class:`bench.evaluate.LoadedRun` of the final model, or of the last checkpoint."""
    from bench.evaluate import LoadedRun, load_run
    from bench.registry import get_algo
    from bench.runfolder import CHECKPOINTS, MODEL, VECNORMALIZE, RunFolder

    if not checkpoint:
        try:
            return load_run(run_dir)
        except ValueError as exc:
            raise UserError(f"run '{run_dir}' cannot be evaluated: {exc}; pass checkpoint for a run in progress",
                            settings=["checkpoint"])
    folder = RunFolder(run_dir)
    if not folder.has_checkpoint():
        raise UserError(f"run '{run_dir}' has no {CHECKPOINTS}/{MODEL} yet; wait for its first checkpoint")
    manifest = folder.read_manifest()
    run = LoadedRun(run_dir, manifest, get_algo(manifest["algo"]).load_class().load(str(folder.checkpoint_model),
                                                                                   device="cpu"))
    if (manifest.get("hyperparams") or {}).get("normalize"):
        with open(folder.checkpoints / VECNORMALIZE, "rb") as fh:
            run.vecnormalize = pickle.load(fh)
    return run


def _offsets(env) -> tuple[float, float]:
    """Robot minus reference at the clock: trunk forward velocity, block-relative trunk x."""
    d, ref = env.unwrapped.data, env.ref
    i = min(max(env.clock, 0), ref.last)
    return float(d.qvel[0] - ref.vel[i, 0]), float(d.qpos[0] - env._near() - ref.pos[i, 0])


def measure(run, height: float, x: float, episodes: int, noise: float, seed_base: int = 10_000,
            open_loop: bool = False, action_noise: float = 0.0) -> list[dict]:
    """Per-episode rows (module docstring); ``open_loop``: the stage's stored actions instead of the
    policy (zeros after their end; zeros throughout for a residual wrapper, which adds them), i.e. the
    reference replayed from the noisy starts (the baseline); ``action_noise``: N(0, sigma) added to
    each action, drawn from ``default_rng(seed_base + episode)``."""
    from bench.registry import get_algo, get_env

    entry = get_env(run.manifest["env"])
    env = get_algo(run.manifest["algo"]).wrap_env(entry.make(reset_noise_scale=noise),
                                                  run.manifest.get("hyperparams") or {}, entry, training=False)
    rows = []
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed_base + i, options={"height": height, "x": x})
            rng = np.random.default_rng(seed_base + i)
            terms: list[list[float]] = []
            failed_at, n_ok, done, length, info = -1, None, False, 0, {}
            stored = env.buffer.trajectory(env.ref.stage)["actions"] if open_loop else None
            if open_loop and getattr(env.params, "residual", False):
                stored = np.zeros_like(stored)
            while not done:
                if open_loop:
                    action = stored[length] if length < len(stored) else np.zeros(12)
                else:
                    action, _ = run.model.predict(run.normalize(obs), deterministic=True)
                if action_noise > 0.0:
                    action = np.asarray(action, dtype=np.float64) + rng.normal(0.0, action_noise, 12)
                obs, _, terminated, truncated, info = env.step(action)
                length += 1
                # the env latches success: once past the reference, the rest cannot change the result
                done = terminated or truncated or (info["is_success"] and info["ref_clock"] > info["ref_length"])
                if info["imitating"]:
                    terms.append([info["r_imi"], *(info[t] for t in TERM_NAMES), *_offsets(env)])
                    if failed_at < 0 and hasattr(env, "tracking_failed") and env.tracking_failed():
                        failed_at, n_ok = int(info["ref_clock"]), len(terms)
            t = np.asarray(terms) if terms else np.full((1, 3 + len(TERM_NAMES)), np.nan)
            ok = t[:n_ok]  # up to the step the early-termination test fires (all imitated steps if never)
            rows.append({"episode": i, "is_success": bool(info.get("is_success")), "length": length,
                         "imitating_steps": len(terms), "r_imi_sum": float(np.nansum(t[:, 0])),
                         "r_imi_mean": float(np.nanmean(t[:, 0])), **{f"{n}_mean": float(np.nanmean(t[:, j + 1]))
                                                                       for j, n in enumerate(TERM_NAMES)},
                         "vx_minus_ref": float(np.nanmean(ok[:, -2])), "dx_end": float(ok[-1, -1]),
                         "tracking_failed_at": failed_at, "ref_length": int(info.get("ref_length", -1))})
    finally:
        env.close()
    return rows


def summary(rows: list[dict], **meta: Any) -> dict[str, Any]:
    steps = sum(r["imitating_steps"] for r in rows)
    return {**meta, "episodes": len(rows), "success_rate": float(np.mean([r["is_success"] for r in rows])),
            "r_imi_while_imitating": sum(r["r_imi_sum"] for r in rows) / steps if steps else float("nan"),
            "imitating_steps": steps,
            "tracking_failures": int(sum(r["tracking_failed_at"] >= 0 for r in rows))}


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    from bench.io import atomic_write_csv, atomic_write_json, ensure_writable_dir
    from bench.runfolder import MANIFEST, RunFolder

    ap = argparse.ArgumentParser(prog="python -m bench.ctorl.tracking", description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", type=Path, required=True, help="a cto-rl run folder (<out>/<env>/cto-rl/seed<k>)")
    ap.add_argument("--checkpoint", action="store_true", help="use the last checkpoint (a run still training)")
    ap.add_argument("--height", type=float, default=0.4)
    ap.add_argument("--x", type=float, default=0.0)
    ap.add_argument("--noise", type=float, default=0.02, help="reset noise on the joint angles (rad)")
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--open-loop", action="store_true", help="replay the stage's stored actions (the baseline)")
    ap.add_argument("--action-noise", type=float, default=0.0, metavar="SIGMA",
                    help="add N(0, SIGMA) to every action (e.g. exploration noise on --open-loop)")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    try:
        if a.episodes < 1:
            raise UserError(f"--episodes must be >= 1, got {a.episodes}")
        if not a.action_noise >= 0.0:
            raise UserError(f"--action-noise must be >= 0 (a standard deviation), got {a.action_noise}")
        folder = RunFolder(a.run)
        if not folder.has_manifest():
            raise UserError(f"'{a.run}' is not a run folder (no {MANIFEST}); pass <out>/<env>/cto-rl/seed<k>")
        if a.open_loop:  # no policy: only the manifest's wrapper settings are used
            from bench.evaluate import LoadedRun

            run = LoadedRun(a.run, folder.read_manifest(), None)
        else:
            run = load(a.run, a.checkpoint)
        if run.manifest.get("algo") != "cto-rl":
            raise UserError(f"'{a.run}' is a {run.manifest.get('algo')} run, not cto-rl; pass a cto-rl run folder")
        ensure_writable_dir(a.out)
        rows = measure(run, a.height, a.x, a.episodes, a.noise, open_loop=a.open_loop, action_noise=a.action_noise)
    except UserError as exc:
        print(f"error: {exc.shown(parser_flags(ap))}", file=__import__("sys").stderr)
        return 2
    atomic_write_csv(a.out / "tracking.csv", pd.DataFrame(rows))
    steps = 0 if a.open_loop else int(run.model.num_timesteps)
    atomic_write_json(a.out / "summary.json", summary(rows, run=a.run.name, steps=steps, height=a.height, x=a.x,
                                                      noise=a.noise, checkpoint=a.checkpoint,
                                                      open_loop=a.open_loop, action_noise=a.action_noise))
    print(pd.Series(summary(rows, steps=steps)).to_string())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
