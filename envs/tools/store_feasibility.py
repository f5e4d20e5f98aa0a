"""Check a feasibility solution (from feasibility_cma.py) under the env's own
settings and store it as a small asset in envs/assets/feasibility/.

    python envs/tools/store_feasibility.py /tmp/feas/hurdle_h020.npz [--keep-after 10]

The action sequence is replayed through ``gymnasium.make(env_id,
reset_noise_scale=0).step`` from ``reset(seed=0, options={height, x})``; it
is trimmed to ``keep_after`` control steps after the first success, and it
must not terminate within what is kept. The JSON records the task, the
result and physical statistics taken at every 2 ms physics step (peak joint
speeds against the URDF limits, peak actuator torque and the share of steps
at the torque limit, trunk apex).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402

import envs  # noqa: E402,F401
from envs.laikago import ACTION_SCALE, STAND_POSE  # noqa: E402

DEST = Path(__file__).resolve().parents[1] / "assets" / "feasibility"


def physical_stats(env_id: str, h: float, x: float, actions: np.ndarray) -> dict:
    env = gym.make(env_id, reset_noise_scale=0.0)
    env.reset(seed=0, options={"height": h, "x": x})
    b = env.unwrapped
    m, d = b.model, b.data
    limit = m.actuator_forcerange[:, 1]
    speeds, torques, sat, apex, min_up, over = [], [], 0, 0.0, 1.0, 0
    vmax = np.tile([52.4, 28.6, 28.6], 4)
    n = 0
    for a in actions:
        d.ctrl[:] = STAND_POSE + ACTION_SCALE * np.clip(a, -1, 1)
        for _ in range(b.frame_skip):
            mujoco.mj_step(m, d)
            speeds.append(np.abs(d.qvel[6:]).copy())
            torques.append(np.abs(d.actuator_force).copy())
            sat += int(np.any(np.abs(d.actuator_force) >= limit - 1e-6))
            over += int(np.any(np.abs(d.qvel[6:]) > vmax))
            apex = max(apex, float(d.qpos[2]))
            min_up = min(min_up, float(1 - 2 * (d.qpos[4] ** 2 + d.qpos[5] ** 2)))
            n += 1
    sp, tq = np.max(speeds, 0).reshape(4, 3), np.max(torques, 0).reshape(4, 3)
    return {
        "peak_joint_speed_rad_s": {"abduction": float(sp[:, 0].max()), "hip": float(sp[:, 1].max()), "knee": float(sp[:, 2].max())},
        "urdf_speed_limit_rad_s": {"abduction": 52.4, "hip": 28.6, "knee": 28.6},
        "share_of_physics_steps_over_a_speed_limit": round(over / n, 4),
        "peak_torque_Nm": {"abduction": float(tq[:, 0].max()), "hip": float(tq[:, 1].max()), "knee": float(tq[:, 2].max())},
        "torque_limit_Nm": {"abduction": 20.0, "hip": 55.0, "knee": 55.0},
        "share_of_physics_steps_with_a_saturated_motor": round(sat / n, 3),
        "trunk_apex_z_m": apex,
        "min_trunk_up_z": min_up,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("npz", type=Path)
    ap.add_argument("--keep-after", type=int, default=10)
    ap.add_argument("--dest", type=Path, default=DEST)
    args = ap.parse_args()
    meta = json.loads(args.npz.with_suffix(".json").read_text())
    acts = np.load(args.npz)["actions"]
    env_id, h, x = meta["env_id"], float(meta["height"]), float(meta["x"])
    env = gym.make(env_id, reset_noise_scale=0.0)
    env.reset(seed=0, options={"height": h, "x": x})
    first = None
    for t, a in enumerate(acts):
        _, _, term, trunc, info = env.step(a)
        if info["is_success"] and first is None:
            first = t
        if term:
            break
        if first is not None and t >= first + args.keep_after:
            break
    if first is None:
        raise SystemExit(f"{args.npz}: no success when replayed through env.step")
    if term:
        raise SystemExit(f"{args.npz}: terminated at step {t} within the kept part (success at {first})")
    kept = acts[: t + 1]
    out = {
        "env_id": env_id, "height": h, "x": x, "reset": {"seed": 0, "options": {"height": h, "x": x}},
        "make_kwargs": {"reset_noise_scale": 0.0},
        "n_steps": int(len(kept)), "control_dt_s": env.unwrapped.dt, "first_success_step": int(first),
        "first_success_time_s": round((first + 1) * env.unwrapped.dt, 3),
        "terminated": False, "source": {k: meta[k] for k in ("evals", "wall_s", "knot_steps", "search_min_up_z") if k in meta},
        "found_by": "envs/tools/feasibility_cma.py (CMA-ES over knots of sagittally symmetric joint offsets)",
        **physical_stats(env_id, h, x, kept),
    }
    args.dest.mkdir(parents=True, exist_ok=True)
    stem = args.dest / args.npz.stem
    np.savez_compressed(stem.with_suffix(".npz"), actions=kept.astype(np.float64))
    # check the stored file itself replays to success
    env.reset(seed=0, options={"height": h, "x": x})
    ok = False
    for a in np.load(stem.with_suffix(".npz"))["actions"]:
        _, _, term, _, info = env.step(a)
        ok = info["is_success"]
        if term:
            break
    if not ok or term:
        stem.with_suffix(".npz").unlink()
        raise SystemExit("stored actions do not replay to success; not stored")
    stem.with_suffix(".json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
