"""Contract tests for every registered Laikago environment."""

import subprocess
import sys
import warnings

import re

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs
from envs.laikago import (
    BLOCK_GAP,
    OBS_DIM,
    OBS_LAYOUT,
    SENSING_RANGE,
    STAND_POSE,
    OpenLoopRollout,
    Task,
    block_sensor,
    replay_actions,
)


@pytest.fixture(params=envs.ENV_IDS)
def env_id(request):
    """Every registered Laikago env gets every contract test."""
    return request.param


def test_registry_imports_no_simulator():
    code = "import sys, envs, gymnasium; assert 'mujoco' not in sys.modules; assert 'envs.laikago' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_make_spaces_and_time_limit(env_id):
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == 600
    assert env.action_space.shape == (12,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert env.observation_space.shape == (OBS_DIM,)
    assert env.unwrapped.dt == pytest.approx(0.03)
    timestep, substeps = envs.PHYSICS[env_id.rsplit("-", 1)[1]]  # v0: 2 ms x 15, v1: 5 ms x 6
    assert env.unwrapped.model.opt.timestep == pytest.approx(timestep)
    assert env.unwrapped.frame_skip == substeps
    obs, info = env.reset(seed=1)
    assert obs.shape == (OBS_DIM,) and np.all(np.isfinite(obs))


def test_make_with_module_prefix(env_id):
    env = gym.make(f"envs:{env_id}")
    assert env.spec.id == env_id


def test_gymnasium_check_env(env_id):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id).unwrapped  # made outside: gymnasium warns that v0 has a newer version
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True)


def test_reward_equals_sum_of_info_terms(env_id):
    env = gym.make(env_id)
    env.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(60):
        _, r, term, trunc, info = env.step(env.action_space.sample() * 0.5)
        assert r == info["reward_forward"] + info["reward_ctrl"] + info["reward_orientation"]
        if term or trunc:
            env.reset()


def test_reward_weights_are_constructor_args(env_id):
    a = np.full(12, 0.5, dtype=np.float32)
    env = gym.make(env_id, ctrl_cost_weight=0.0, orientation_cost_weight=0.0, reset_noise_scale=0.0)
    env.reset(seed=0, options={"height": 0.1, "x": 3.0})
    _, r, _, _, info = env.step(a)
    assert info["reward_ctrl"] == 0.0 and info["reward_orientation"] == 0.0
    assert r == info["reward_forward"]
    env = gym.make(env_id, ctrl_cost_weight=0.1, reset_noise_scale=0.0)
    env.reset(seed=0, options={"height": 0.1, "x": 3.0})
    _, _, _, _, info = env.step(a)
    assert info["reward_ctrl"] == pytest.approx(-0.1 * 12 * 0.25)


def test_task_parameters_options_kwargs_and_sampling(env_id):
    env = gym.make(env_id)
    _, info = env.reset(seed=0, options={"height": 0.25, "x": 4.0})
    assert info["height"] == 0.25 and info["x"] == 4.0 and info["is_success"] is False
    _, _, _, _, info = env.step(env.action_space.sample())
    assert info["height"] == 0.25 and info["x"] == 4.0 and "is_success" in info
    # the evaluator sweeps one parameter; the other keeps being sampled
    _, info = env.reset(options={"height": 0.05})
    assert info["height"] == 0.05 and 0.0 <= info["x"] <= 10.0
    env = gym.make(env_id, height=0.3, x=1.5)
    _, info = env.reset(seed=5)
    assert (info["height"], info["x"]) == (0.3, 1.5)
    _, info = env.reset(options={"x": 2.0})
    assert (info["height"], info["x"]) == (0.3, 2.0)
    env = gym.make(env_id)
    hs, xs = [], []
    for s in range(200):
        _, info = env.reset(seed=s)
        hs.append(info["height"])
        xs.append(info["x"])
    assert 0.0 <= min(hs) < 0.05 and 0.35 < max(hs) <= 0.4
    assert 0.0 <= min(xs) < 1.0 and 9.0 < max(xs) <= 10.0
    with pytest.raises(ValueError):
        env.reset(options={"heigth": 0.1})


def test_block_geometry_follows_task(env_id):
    env = gym.make(env_id)
    base = env.unwrapped
    gid = base.model.geom("block").id
    env.reset(seed=0, options={"height": 0.3, "x": 2.0})
    w = base.current_task.width
    assert base.model.geom_size[gid][[0, 2]] == pytest.approx([w / 2, 0.15])
    assert base.model.geom_pos[gid] == pytest.approx([BLOCK_GAP + 2.0 + w / 2, 0, 0.15])
    env.reset(options={"height": 0.0, "x": 2.0})
    assert base.model.geom_pos[gid][2] < -5  # height 0: block buried far below the floor


def test_block_sensor_range():
    t = Task("hurdle", 0.3, 5.0, 0.6)
    assert np.array_equal(block_sensor(0.0, t), np.zeros(4))  # 5.5 m away: absent
    v = block_sensor(t.near - SENSING_RANGE + 0.01, t)
    assert v[0] == 1.0 and v[1] == 0.3 and v[2] == 0.6 and v[3] == pytest.approx(SENSING_RANGE - 0.01)
    assert block_sensor(t.near + 0.3, t)[0] == 1.0  # on top: still sensed
    assert np.array_equal(block_sensor(t.far + 0.01, t), np.zeros(4))  # passed


def test_observation_layout(env_id):
    """Each OBS_LAYOUT slice holds the documented quantity, checked against known values."""
    slices = sorted(OBS_LAYOUT.values(), key=lambda sl: sl.start)
    assert slices[0].start == 0 and slices[-1].stop == OBS_DIM
    assert all(a.stop == b.start for a, b in zip(slices, slices[1:]))  # contiguous, no overlap
    env = gym.make(env_id, reset_noise_scale=0.0)
    obs, _ = env.reset(seed=0, options={"height": 0.2, "x": 1.0})
    base = env.unwrapped
    assert obs[OBS_LAYOUT["joint_pos"]] == pytest.approx(STAND_POSE)  # the documented standing pose
    assert obs[OBS_LAYOUT["trunk_height"]] == pytest.approx([0.4316], abs=5e-4)  # feet touching (README)
    assert obs[OBS_LAYOUT["trunk_quat"]] == pytest.approx([1, 0, 0, 0])
    assert np.array_equal(obs[OBS_LAYOUT["joint_vel"]], np.zeros(12))
    assert np.array_equal(obs[OBS_LAYOUT["prev_action"]], np.zeros(12))
    assert obs[OBS_LAYOUT["block_sensor"]] == pytest.approx([1, 0.2, base.current_task.width, 1.5])
    a = np.linspace(-1.5, 1.5, 12)  # partly outside [-1, 1]: the observation holds the clipped action
    obs, *_ = env.step(a)
    assert np.array_equal(obs[OBS_LAYOUT["prev_action"]], np.clip(a, -1, 1))
    for _ in range(30):  # ~1 s standing still
        obs, *_ = env.step(np.zeros(12))
    assert np.array_equal(obs[OBS_LAYOUT["foot_contact"]], np.ones(4))  # four feet on the floor
    assert obs[OBS_LAYOUT["trunk_height"]][0] == pytest.approx(0.4254, abs=3e-3)  # settled (README)
    # lifted 0.3 m into the air: no contact; known joint speeds and trunk velocities land in their slots
    base.data.qpos[2] += 0.3
    base.data.qvel[:] = 0.0
    base.data.qvel[0:3] = [0.5, -0.25, 1.0]
    base.data.qvel[6:18] = np.arange(12) * 0.1
    mujoco.mj_forward(base.model, base.data)
    obs = base._get_obs()
    assert np.array_equal(obs[OBS_LAYOUT["foot_contact"]], np.zeros(4))
    assert obs[OBS_LAYOUT["joint_vel"]] == pytest.approx(np.arange(12) * 0.1)
    assert obs[OBS_LAYOUT["trunk_linvel_world"]] == pytest.approx([0.5, -0.25, 1.0])
    assert obs[OBS_LAYOUT["trunk_angvel_body"]] == pytest.approx([0, 0, 0])


@pytest.mark.parametrize("options, message", [
    ({"x": float("nan")}, "task parameter 'x' must be a finite number in [0.0, 10.0] m, got nan"),
    ({"x": float("inf")}, "'x' must be a finite number in [0.0, 10.0] m, got inf"),
    ({"x": -0.5}, "'x' must be a finite number in [0.0, 10.0] m, got -0.5"),
    ({"x": 10.5}, "got 10.5"),
    ({"height": 0.45}, "task parameter 'height' must be a finite number in [0.0, 0.4] m, got 0.45"),
    ({"height": -0.01}, "'height' must be a finite number in [0.0, 0.4] m"),
    ({"height": True}, "task parameter 'height' must be a number in [0.0, 0.4] m, got True (bool)"),
    ({"x": "2"}, "'x' must be a number in [0.0, 10.0] m, got '2' (str)"),
])
def test_bad_reset_options_are_rejected(env_id, options, message):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=re.escape(message)):
        env.reset(seed=0, options=options)
    with pytest.raises(ValueError, match=re.escape(message.split(" m,")[0])):
        gym.make(env_id, **options).reset(seed=0)  # the same check for constructor values


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_is_rejected_before_simulating(env_id, bad):
    env = gym.make(env_id)
    env.reset(seed=0)
    base = env.unwrapped
    before = base.data.qpos.copy()
    a = np.zeros(12)
    a[4] = bad
    with pytest.raises(ValueError, match=r"action must be finite, got NaN/inf at indices \[4\]"):
        env.step(a)
    assert np.array_equal(base.data.qpos, before)  # nothing was simulated


def test_registry_reads_the_envs_task_ranges():
    from bench.registry import ENVS

    for env_id in envs.ENV_IDS:
        assert ENVS[env_id].task_params == envs.TASK_PARAM_RANGES


def test_same_seed_same_actions_bit_identical(env_id):
    acts = np.random.default_rng(7).uniform(-1, 1, (80, 12)) * 0.6
    runs = []
    for _ in range(2):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=123)
        traj = [obs]
        for a in acts:
            obs, r, term, trunc, _ = env.step(a)
            traj.append(np.append(obs, r))
            if term:
                break
        runs.append(traj)
    assert len(runs[0]) == len(runs[1])
    for u, v in zip(*runs):
        assert np.array_equal(u, v)


def test_open_loop_rollout_matches_env_step(env_id):
    env = gym.make(env_id, reset_noise_scale=0.0)
    kind = env.unwrapped.task_kind
    w = env.unwrapped.current_task.width
    rng = np.random.default_rng(0)
    T = 70
    acts = rng.uniform(-1, 1, (4, T, 12)) * np.array([0.2, 0.3, 0.6, 0.9])[:, None, None]
    tasks = [Task(kind, h, x, w) for h, x in [(0.0, 0.0), (0.2, 0.0), (0.4, 1.0), (0.1, 0.5)]]
    env.reset(seed=0, options={"height": 0.0, "x": 0.0})
    with OpenLoopRollout(env, nthread=2) as ro:
        res = ro.run(acts, tasks=tasks)
    with OpenLoopRollout(env, nthread=1, chunk=3) as ro1:  # chunking changes nothing
        res1 = ro1.run(acts, tasks=tasks)
    assert np.array_equal(res.qpos, res1.qpos) and np.array_equal(res.reward, res1.reward)
    for b, t in enumerate(tasks):
        rep = replay_actions(env, acts[b], seed=0, options={"height": t.height, "x": t.x})
        L = len(rep["rewards"])
        assert L == res.length[b]
        assert np.array_equal(rep["qpos"], res.qpos[b, : L + 1])
        assert np.array_equal(rep["rewards"], res.reward[b, :L])
        assert rep["terminated"] == bool(res.terminated[b].any())
        assert rep["is_success"] == bool(res.is_success[b])
        ret = 0.0
        for r in rep["rewards"]:
            ret = ret + r
        assert ret == res.returns[b]
        assert np.all(res.reward[b, L:] == 0)


def test_pickle_roundtrip(env_id):
    import pickle

    env = gym.make(env_id, height=0.2, ctrl_cost_weight=0.05).unwrapped
    env2 = pickle.loads(pickle.dumps(env))
    assert type(env2) is type(env) and env2.task_kind == env.task_kind
    assert env2.params == env.params
    _, info = env2.reset(seed=0)
    assert info["height"] == 0.2


def test_envs_never_import_bench():
    """envs is the lower layer: no module or tool under envs/ imports bench."""
    from pathlib import Path

    root = Path(envs.__file__).parent
    offenders = [str(p.relative_to(root)) for p in root.rglob("*.py")
                 if re.search(r"^\s*(from|import)\s+bench\b", p.read_text(), re.M)]
    assert offenders == []


def test_registered_time_limit_is_the_modules_constant():
    from envs.laikago import MAX_EPISODE_STEPS

    for env_id in envs.ENV_IDS:
        assert gym.spec(env_id).max_episode_steps == MAX_EPISODE_STEPS
