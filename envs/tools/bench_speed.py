"""Speed of the Laikago envs vs the raw MuJoCo physics they contain.

    python envs/tools/bench_speed.py [--steps 3000] [--repeats 3]

Prints, for the same model, block and action pattern:
* raw mj_step: ``mujoco.mj_step(model, data, nstep=frame_skip)`` with the
  same ctrl as env.step (no Python per physics step) -> control steps/s,
* env.step (unwrapped, no TimeLimit / checker wrappers) -> steps/s,
* gym.make(...) env (with its wrappers),
* OpenLoopRollout throughput (1 and 2 threads) in control steps/s,
and the ratio env.step time / raw time (target <= 2). Best of ``repeats``
runs is reported, because the machine is shared.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402

import envs  # noqa: E402,F401
from envs.laikago import ACTION_SCALE, STAND_POSE, OpenLoopRollout  # noqa: E402


def actions(n: int, seed: int = 0) -> np.ndarray:
    # small smooth random actions: the robot keeps moving but rarely falls
    rng = np.random.default_rng(seed)
    return np.clip(np.cumsum(rng.normal(0, 0.02, (n, 12)), axis=0), -0.2, 0.2)


def time_raw(env, acts) -> float:
    b = env.unwrapped
    env.reset(seed=0, options={"height": 0.0, "x": 5.0})
    m, d, k = b.model, b.data, b.frame_skip
    ctrls = STAND_POSE + ACTION_SCALE * acts
    t = time.perf_counter()
    for c in ctrls:
        d.ctrl[:] = c
        mujoco.mj_step(m, d, nstep=k)
    return time.perf_counter() - t


def time_env(env, acts) -> float:
    env.reset(seed=0, options={"height": 0.0, "x": 5.0})
    step = env.step
    t = time.perf_counter()
    for a in acts:
        step(a)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--env", default="LaikagoHurdle-v0")
    args = ap.parse_args()
    acts = actions(args.steps)
    wrapped = gym.make(args.env, reset_noise_scale=0.0, max_episode_steps=10**9)
    raw_env = wrapped.unwrapped
    k = raw_env.frame_skip
    best = {}
    for _ in range(args.repeats):
        for name, fn in (("raw", lambda: time_raw(raw_env, acts)), ("env", lambda: time_env(raw_env, acts)),
                         ("make", lambda: time_env(wrapped, acts))):
            best[name] = min(best.get(name, np.inf), fn())
    # batched open-loop rollouts: 16 sequences of 200 control steps
    B, T = 16, 200
    batch = np.stack([actions(T, s) for s in range(B)])
    raw_env.reset(seed=0, options={"height": 0.2, "x": 0.0})
    for nthread in (1, 2):
        with OpenLoopRollout(raw_env, nthread=nthread) as ro:
            ro.run(batch[:2])
            t = min(_timed(ro.run, batch) for _ in range(args.repeats))
        best[f"rollout{nthread}"] = t
    n = args.steps
    raw_sps = n / best["raw"]
    print(f"model dt {raw_env.model.opt.timestep} s, frame_skip {k}, control dt {raw_env.dt} s")
    print(f"{'what':44s} {'control steps/s':>16s} {'physics steps/s':>16s} {'x raw time':>10s}")
    rows = [
        ("raw mj_step(nstep=%d) + ctrl write" % k, best["raw"]),
        ("env.unwrapped.step", best["env"]),
        ("gym.make env.step (wrappers)", best["make"]),
    ]
    for name, t in rows:
        print(f"{name:44s} {n / t:16.0f} {n * k / t:16.0f} {t / best['raw']:10.2f}")
    for nthread in (1, 2):
        t = best[f"rollout{nthread}"]
        print(f"{'OpenLoopRollout %d thread(s), %dx%d' % (nthread, B, T):44s} {B * T / t:16.0f} {B * T * k / t:16.0f} "
              f"{(t / (B * T)) / (1 / raw_sps):10.2f}")
    print(f"ratio env.step / raw physics: {best['env'] / best['raw']:.2f} (target <= 2)")


def _timed(fn, *a) -> float:
    t = time.perf_counter()
    fn(*a)
    return time.perf_counter() - t


if __name__ == "__main__":
    main()
