"""The imitation wrapper: exact reference replay, perturbation, clock, stage choice, options, checkers."""

import mujoco
import numpy as np
import pytest

from bench.ctorl.imitation import EXTRA_OBS


def _replay(env, k, actions=None, extra=3):
    """Reset onto stage k's own task (block at x = 0) and step its stored actions (or `actions`)."""
    buf = env.buffer
    env.reset(seed=buf.manifest["reset_seed"], options={"height": float(buf.heights[k]), "x": 0.0})
    assert env.ref.stage == k and env.clock == 0
    F = env.ref.last
    acts = buf.arrays["actions"][k] if actions is None else actions
    infos, rewards = [], []
    for t in range(F + extra):
        _, r, term, _, info = env.step(acts[t])
        infos.append(info)
        rewards.append(r)
        if term:
            break
    return F, infos, rewards


@pytest.mark.parametrize("env_id, k", [("LaikagoJumpUp-v0", 0), ("LaikagoJumpUp-v0", 8), ("LaikagoHurdle-v0", 5)])
def test_reference_replay_has_maximal_imitation_until_first_success(make_v1, env_id, k):
    env = make_v1(env_id, w_imi=0.25)
    F, infos, rewards = _replay(env, k)
    assert F == env.buffer.arrays["first_success_step"][k] + 1
    for t in range(F):  # steps 1..F reach reference states 1..F
        i = infos[t]
        assert i["imitating"] and i["ref_clock"] == t + 1
        assert i["r_imi"] == pytest.approx(1.0, abs=1e-12)
        assert all(i[n] == pytest.approx(1.0, abs=1e-12) for n in ("r_pose", "r_vel", "r_ee", "r_root_pose", "r_root_vel"))
        assert rewards[t] == pytest.approx(0.25 * 1.0 + 0.75 * i["r_task"], abs=1e-12)
    assert infos[F - 1]["is_success"]  # the reference's first success is the last imitated state
    for i, r in zip(infos[F:], rewards[F:]):  # afterwards the imitation term drops out
        assert not i["imitating"] and i["r_imi"] == 0.0 and r == i["r_task"]


def test_residual_mode_replays_the_reference_with_zero_policy_action(make_v1):
    env = make_v1(residual=True)
    F, infos, _ = _replay(env, 3, actions=np.zeros((200, 12)))
    assert all(i["r_imi"] == pytest.approx(1.0, abs=1e-12) for i in infos[:F])
    # without residual mode zero actions stand still and do not imitate the jump
    F, infos, _ = _replay(make_v1(), 3, actions=np.zeros((200, 12)))
    assert min(i["r_imi"] for i in infos[:F]) < 0.5


def test_perturbing_the_state_lowers_imitation(make_v1):
    env = make_v1()
    env.reset(seed=0, options={"height": 0.2, "x": 0.0})
    base = env.unwrapped
    exact = env.imitation_terms()
    assert sum(exact.values()) == pytest.approx(5.0, abs=1e-12)
    lows = []
    for eps in (0.02, 0.1):
        base.data.qpos[7:19] = env.ref.q[0] + eps
        mujoco.mj_forward(base.model, base.data)
        t = env.imitation_terms()
        assert t["r_pose"] == pytest.approx(np.exp(-5.0 * 12 * eps**2))
        assert t["r_ee"] < 1.0 and t["r_root_pose"] == pytest.approx(1.0)
        lows.append(t["r_pose"])
    assert lows[1] < lows[0] < 1.0
    base.data.qpos[0] += 0.3  # trunk 0.3 m off the reference's block-relative position
    mujoco.mj_forward(base.model, base.data)
    assert env.imitation_terms()["r_root_pose"] == pytest.approx(np.exp(-20.0 * 0.09))


def test_clock_waits_at_s0_until_the_start_distance_is_reached(make_v1):
    env = make_v1()
    obs, info = env.reset(seed=0, options={"height": 0.3, "x": 2.0})
    assert info["ref_clock"] == -1 and not info["imitating"]
    assert obs.shape == (55 + EXTRA_OBS,) and obs[55] == 0.0 and obs[56] == 0.0
    np.testing.assert_array_equal(obs[57:], env.ref.q[0])
    for _ in range(5):  # standing still 2 m short of the start: compared with s_0, clock stopped
        obs, _, _, _, info = env.step(np.zeros(12))
        assert info["ref_clock"] == -1 and obs[55] == 0.0
        assert info["r_root_pose"] < np.exp(-20.0 * 1.9**2) and info["r_pose"] > 0.9
    base = env.unwrapped
    base.data.qpos[0] += 2.0  # now at the start distance from the block
    mujoco.mj_forward(base.model, base.data)
    _, _, _, _, info = env.step(np.zeros(12))
    assert info["ref_clock"] == 0 and info["imitating"]
    obs, _, _, _, info = env.step(np.zeros(12))
    assert info["ref_clock"] == 1 and obs[55] == pytest.approx(1 / env.ref.last)
    np.testing.assert_array_equal(obs[57:], env.ref.q[2])


@pytest.mark.parametrize("h, stage", [(0.0, 0), (0.01, 1), (0.05, 1), (0.0501, 2), (0.2, 4), (0.21, 5), (0.399, 8), (0.4, 8)])
def test_stage_is_the_smallest_height_at_least_h(make_v1, h, stage):
    env = make_v1()
    _, info = env.reset(seed=1, options={"height": h, "x": 5.0})
    assert info["ref_stage"] == stage and info["ref_height"] == pytest.approx(0.05 * stage)


def test_env_samples_the_task_itself(make_v1):
    env = make_v1()
    hs = []
    for s in range(40):
        _, info = env.reset(seed=s)
        hs.append(info["height"])
        assert 0.0 <= info["x"] <= 10.0
        assert info["ref_height"] >= info["height"] - 1e-9 and info["ref_height"] - info["height"] < 0.05 + 1e-9
    assert 0.0 <= min(hs) and max(hs) <= 0.4 and np.std(hs) > 0.05


def test_evaluation_reward_is_the_task_reward(make_v1):
    env = make_v1(training=False, w_imi=0.75)
    env.reset(seed=3, options={"height": 0.1, "x": 0.0})
    for t in range(30):
        _, r, term, _, info = env.step(env.buffer.arrays["actions"][2, t])
        assert r == info["r_task"] and info["r_imi"] == pytest.approx(1.0, abs=1e-12)


def test_reference_state_initialisation(make_v1):
    env = make_v1(rsi=True, rsi_prob=1.0)
    clocks = set()
    for s in range(8):
        obs, info = env.reset(seed=s, options={"height": 0.4, "x": 3.0})
        j = info["ref_clock"]
        assert 0 <= j < env.ref.last
        clocks.add(j)
        base = env.unwrapped
        np.testing.assert_array_equal(base.data.qpos[7:19], env.ref.q[j])
        assert base.data.qpos[0] - base.current_task.near == pytest.approx(env.ref.pos[j, 0])
        assert env.imitation_terms()["r_root_pose"] == pytest.approx(1.0)
    assert len(clocks) > 3
    # evaluation envs never start in a reference state
    _, info = make_v1(training=False, rsi=True, rsi_prob=1.0).reset(seed=0, options={"x": 3.0})
    assert info["ref_clock"] == -1


@pytest.mark.parametrize("hp", [{}, {"rsi": True, "residual": True}])
def test_env_checkers(make_v1, hp):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    gym_check(make_v1(noise=0.02, **hp), skip_render_check=True)
    sb3_check(make_v1(noise=0.02, **hp), warn=True)


def test_reference_speed_is_distance_over_time_to_first_success(make_v1):
    from bench.ctorl.speed import reference_speeds

    buf = make_v1().buffer
    t = reference_speeds(buf)
    F = int(buf.arrays["first_success_step"][8]) + 1
    q = buf.arrays["qpos"][8]
    assert t.loc[8, "steps"] == F and t.loc[8, "speed"] == pytest.approx((q[F, 0] - q[0, 0]) / (F * 0.03))
    assert t["speed"].between(0.5, 3.0).all()


@pytest.mark.parametrize("task, env_id", [("jump_up", "LaikagoJumpUp-v0"), ("hurdle", "LaikagoHurdle-v0")])
def test_shipped_buffers_are_the_committed_seed0_buffers(task, env_id):
    from pathlib import Path

    from bench.ctorl import default_buffer

    shipped = default_buffer(env_id)
    assert shipped.name == f"{task}.npz"
    for ext in ("npz", "json"):
        committed = Path(__file__).parents[2] / f"results/cto/{task}/curricular/buffer.{ext}"
        assert shipped.with_suffix(f".{ext}").read_bytes() == committed.read_bytes()


def test_space_clock_follows_the_robot_along_the_block(make_v1):
    """clock=space: the reference state is the first one at or beyond the robot's block-relative x
    (running maximum), it never moves back, and the reference ends once the robot is past its end."""
    env = make_v1(clock="space")
    _, info = env.reset(seed=0, options={"height": 0.2, "x": 0.0})
    assert info["ref_clock"] == 0  # the env starts the trunk at the reference's start
    ref, base = env.ref, env.unwrapped
    near = float(base.current_task.near)
    expected = 0
    for _ in range(4):  # standing (zero action): the time clock would be at 4, the space clock follows x
        _, _, _, _, info = env.step(np.zeros(12))
        expected = max(expected, ref.index_at(float(base.data.qpos[0]) - near))
        assert info["ref_clock"] == expected
    assert info["ref_clock"] < 4
    xs = np.maximum.accumulate(ref.pos[:, 0])
    j = int(np.argmax(xs > xs[0] + 0.3))  # a state 0.3 m into the reference
    assert 0 < j < ref.last
    base.data.qpos[0] = xs[j] + near
    mujoco.mj_forward(base.model, base.data)
    _, _, _, _, info = env.step(np.zeros(12))
    x_now = float(base.data.qpos[0]) - near
    assert info["ref_clock"] == ref.index_at(x_now) and abs(info["ref_clock"] - j) <= 2 and info["imitating"]
    base.data.qpos[0] -= 0.2  # moving back does not move the reference back
    mujoco.mj_forward(base.model, base.data)
    _, _, _, _, back = env.step(np.zeros(12))
    assert back["ref_clock"] == info["ref_clock"]
    base.data.qpos[0] = xs[-1] + near + 0.5  # past the reference's last x: imitation has ended
    mujoco.mj_forward(base.model, base.data)
    _, r, _, _, past = env.step(np.zeros(12))
    assert past["ref_clock"] == ref.last + 1 and not past["imitating"] and r == past["r_task"] and past["r_imi"] == 0.0


def test_space_clock_on_the_reference_itself_tracks_it(make_v1):
    """Replaying a stage's own actions, the space clock is the time clock (the committed references move
    forward at every step) and imitation is exact."""
    env = make_v1("LaikagoJumpUp-v0", clock="space")
    F, infos, _ = _replay(env, 4)
    assert [i["ref_clock"] for i in infos[:F]] == list(range(1, F + 1))
    assert all(i["r_imi"] == pytest.approx(1.0, abs=1e-12) for i in infos[:F])
