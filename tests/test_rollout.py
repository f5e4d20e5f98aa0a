"""bench.rollout: the one test-episode loop, and the same numbers as the loops it replaced.

The two ``_old_*`` functions are the loops of bench/evaluate.py (run_episodes) and
bench/ctorl/speed.py (policy_speeds) as they were before :func:`bench.rollout.rollout`, kept here
as the reference: the committed run folders played through them and through the new code give
identical rows (the committed test_episodes.csv are not bit-reproducible on another CPU, so the
comparison is old code against new code on this machine).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bench.rollout import rollout

REPO = Path(__file__).resolve().parents[1]
HOPPER = REPO / "results" / "seed002" / "Hopper-v5" / "vpg" / "seed0"                      # MLP, VecNormalize
JUMP = REPO / "results" / "cto-rl" / "ablation" / "rsi" / "LaikagoJumpUp-v0" / "cto-rl" / "seed0"  # own wrapper, success


class _Env:
    """Counts down ``steps``; reports is_success from step ``success_at`` on."""

    def __init__(self, steps: int = 4, success_at: int | None = 2):
        self.steps, self.success_at, self.resets = steps, success_at, []

    def reset(self, seed=None, options=None):
        self.t, self.resets = 0, [*self.resets, (seed, options)]
        return np.array([0.0]), {"x_position": 0.0}

    def step(self, action):
        self.t += 1
        info = {"x_position": float(self.t)}
        if self.success_at is not None:
            info["is_success"] = self.t >= self.success_at
        return np.array([float(self.t)]), 1.5, False, self.t >= self.steps, info


class _Model:
    """Records what predict is given; its state is the step count (as an LSTM's would be carried)."""

    def __init__(self):
        self.calls = []

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        self.calls.append((float(obs[0]), state, bool(episode_start[0]), deterministic))
        return np.array([0.0]), (0 if state is None else state) + 1


def test_rollout_seeds_normalises_carries_the_state_and_reports_each_step():
    env, model, seen = _Env(), _Model(), []
    ep = rollout(model, env, 7, {"height": 0.1}, normalize=lambda o: o * 10, deterministic=False,
                 on_step=lambda t, info: seen.append((t, info["x_position"])))
    assert (ep.ret, ep.length, ep.reset_info, ep.info, ep.is_success) == (
        6.0, 4, {"x_position": 0.0}, {"x_position": 4.0, "is_success": True}, True)
    assert env.resets == [(7, {"height": 0.1})]
    assert model.calls == [(0.0, None, True, False), (10.0, 1, False, False), (20.0, 2, False, False),
                           (30.0, 3, False, False)]
    assert seen == [(1, 1.0), (2, 2.0), (3, 3.0), (4, 4.0)]
    assert rollout(_Model(), _Env(success_at=None), 0).is_success is None
    model = _Model()
    rollout(model, _Env(steps=1), 0)
    assert model.calls == [(0.0, None, True, True)]  # deterministic by default, no normalisation


def _old_run_episodes(run, episodes, seed_base, env, entry):
    from bench.evaluate import _position

    rows = []
    for i in range(episodes):
        obs, info = env.reset(seed=seed_base + i, options=None)
        start = _position(info, entry.distance_key)
        ret, length, done = 0.0, 0, False
        state, first = None, np.ones(1, dtype=bool)
        while not done:
            action, state = run.model.predict(run.normalize(obs), state=state, episode_start=first,
                                              deterministic=True)
            first = np.zeros(1, dtype=bool)
            obs, reward, terminated, truncated, info = env.step(action)
            ret += float(reward)
            length += 1
            done = terminated or truncated
        row = {"episode": i, "return": ret, "length": length}
        if entry.distance_key is not None:
            row["distance"] = _position(info, entry.distance_key) - start
        if "is_success" in info:
            row["is_success"] = bool(info["is_success"])
        for name in entry.task_params:
            if name in info:
                row[name] = float(info[name])
        rows.append(row)
    return rows


def _env_of(run):
    from bench.registry import get_algo, get_env

    entry = get_env(run.manifest["env"])
    env = get_algo(run.manifest["algo"]).wrap_env(entry.make(), run.manifest.get("hyperparams") or {}, entry,
                                                  training=False)
    return entry, env


@pytest.mark.parametrize("run_dir", [HOPPER, JUMP], ids=["hopper-vpg", "jumpup-cto-rl"])
def test_evaluate_plays_the_committed_runs_as_the_old_loop_did(run_dir):
    from bench.evaluate import load_run, run_episodes

    run = load_run(run_dir)
    entry, env = _env_of(run)
    try:
        old = _old_run_episodes(run, 3, 1_000_000, env, entry)
    finally:
        env.close()
    new = run_episodes(run, 3)
    assert new == old
    assert {"return", "length", "distance"} <= set(new[0]) and (run_dir != JUMP or "is_success" in new[0])


def _old_policy_speeds(run, env, entry, heights, episodes, seed_base):
    dt = float(env.unwrapped.dt)
    rows = []
    for h in heights:
        for i in range(episodes):
            obs, info = env.reset(seed=seed_base + i, options={"height": float(h)})
            x0 = float(info[entry.distance_key])
            t, done, when, dist = 0, False, None, None
            while not done:
                action, _ = run.model.predict(run.normalize(obs), deterministic=True)
                obs, _r, terminated, truncated, info = env.step(action)
                t += 1
                if when is None and info.get("is_success"):
                    when, dist = t * dt, float(info[entry.distance_key]) - x0
                done = terminated or truncated
            rows.append({"height": float(h), "x": float(info["x"]), "episode": i, "is_success": when is not None,
                         "time_to_success_s": when if when else np.nan,
                         "distance_to_success_m": dist if when else np.nan, "speed": dist / when if when else np.nan})
    return rows


def test_ctorl_speed_plays_the_committed_run_as_the_old_loop_did():
    import pandas as pd

    from bench.ctorl.speed import SEED_BASE, policy_speeds
    from bench.evaluate import load_run

    run = load_run(JUMP)
    entry, env = _env_of(run)
    try:
        old = pd.DataFrame(_old_policy_speeds(run, env, entry, [0.05, 0.2], 2, SEED_BASE))
    finally:
        env.close()
    new = pd.DataFrame(policy_speeds(JUMP, [0.05, 0.2], 2))
    pd.testing.assert_frame_equal(new[list(old.columns)], old, check_exact=True)
    assert new["is_success"].any()  # the comparison covers the time and distance to a success
