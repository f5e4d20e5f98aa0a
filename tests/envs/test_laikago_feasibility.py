"""The stored open-loop solutions replay to success under the env's own settings."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from envs.laikago import OpenLoopRollout

ASSETS = Path(envs.__file__).parent / "assets" / "feasibility"
STORED = sorted(p.stem for p in ASSETS.glob("*.json"))


def load(stem):
    meta = json.loads((ASSETS / f"{stem}.json").read_text())
    return meta, np.load(ASSETS / f"{stem}.npz")["actions"]


def test_hurdle_020_asset_exists():
    assert "hurdle_h020" in STORED


@pytest.mark.parametrize("stem", STORED)
def test_stored_solution_replays_to_success(stem):
    meta, acts = load(stem)
    env = gym.make(meta["env_id"], **meta["make_kwargs"])
    _, info = env.reset(**meta["reset"])
    assert info["height"] == meta["height"] and info["x"] == meta["x"]
    for t, a in enumerate(acts):
        _, _, term, trunc, info = env.step(a)
        assert not term, f"terminated at step {t}: {info}"
        if info["is_success"]:
            assert t == meta["first_success_step"]
            break
    assert info["is_success"]
    # physically reasonable: the back-EMF model keeps the joints at or under the
    # URDF speed limits except for brief impact-driven spikes (< 2% of physics steps)
    assert meta["share_of_physics_steps_over_a_speed_limit"] < 0.02
    assert meta["peak_torque_Nm"]["knee"] <= 55.0 + 1e-9


@pytest.mark.parametrize("stem", STORED)
def test_stored_solution_succeeds_in_batched_rollout(stem):
    meta, acts = load(stem)
    env = gym.make(meta["env_id"], **meta["make_kwargs"])
    env.reset(**meta["reset"])
    with OpenLoopRollout(env, nthread=2) as ro:
        res = ro.run(np.stack([acts, acts]))
    assert res.is_success.all() and not res.terminated.any()
    assert np.array_equal(res.qpos[0], res.qpos[1])
