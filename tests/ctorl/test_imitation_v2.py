"""The v2 imitation wrapper (bench.ctorl.imitation_v2): kernels, hand-over, early termination, RSI,
phases and rewards, observation, feet relative to the actual block; v1 manifests still rebuild v1."""

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from bench.ctorl.imitation import CTOImitation, ImitationParams
from bench.ctorl.imitation_v2 import TERMS, ImitationV2, term_errors

REPO = Path(__file__).parents[2]
NO_RSI = {"rsi": False}


def _teleport(env, j, dx=0.0, joint=0.0):
    """Put the robot in reference state j (block-relative), trunk dx m ahead, joints offset."""
    base, ref = env.unwrapped, env.ref
    base.data.qpos[:] = ref.qpos[j]
    base.data.qpos[0] = ref.pos[j, 0] + float(base.current_task.near) + dx
    base.data.qpos[7:19] += joint
    base.data.qvel[:] = ref.qvel[j]
    mujoco.mj_forward(base.model, base.data)


@pytest.mark.parametrize("env_id", ["LaikagoJumpUp-v0", "LaikagoJumpUp-v1"])
def test_default_is_v2_and_kernels_equal_one_on_the_reference(make_wrapped, env_id):
    env = make_wrapped(env_id, **NO_RSI, w_imi=0.4)
    assert isinstance(env, ImitationV2) and env.observation_space.shape == (55 + 2 + 3 * 19,)
    k = 8  # 0.4 m stage, replayed open loop from its own noise-free start (block at x = 0)
    env.reset(seed=env.buffer.manifest["reset_seed"], options={"height": 0.4, "x": 0.0})
    assert env.clock == 0
    F = env.ref.last
    for t in range(F + 2):
        _, r, term, _, info = env.step(env.buffer.arrays["actions"][k, t])
        if t < F:
            assert info["imitating"] and info["ref_clock"] == t + 1 and not term
            assert all(info[n] == pytest.approx(1.0, abs=1e-12) for n in TERMS)
            bounded = float(np.clip(info["r_task"], -1.0, 1.0))
            assert r == pytest.approx(0.4 * 1.0 + 0.6 * bounded, abs=1e-12)
        else:  # after the reference: no imitation term, the same task weight 0.6, unbounded
            assert not info["imitating"] and info["r_imi"] == 0.0 and r == pytest.approx(0.6 * info["r_task"])


def test_kernel_scales_make_a_one_step_phase_error_cost_half(make_wrapped):
    env = make_wrapped(**NO_RSI)
    f, s = env.ref_features[8], env.scales[8]
    e = term_errors(f.at(slice(1, None)), f.at(slice(None, -1)))
    for t in TERMS:
        assert math.exp(-s[t] * float(np.mean(e[t]))) == pytest.approx(0.5, rel=1e-9)
    # kernel_at_step rescales every term: 0.25 at the mean one-step error
    s2 = make_wrapped(**NO_RSI, kernel_at_step=0.25).scales[8]
    assert all(s2[t] == pytest.approx(2.0 * s[t]) for t in TERMS)


def test_no_imitation_term_and_no_standing_bonus_during_the_approach(make_wrapped):
    env = make_wrapped(**NO_RSI, w_imi=0.5)
    obs, info = env.reset(seed=0, options={"height": 0.4, "x": 3.0})
    assert info["ref_clock"] == -1 and obs[55] == 0.0 and obs[56] == 0.0
    for _ in range(3):  # standing in s_0's pose 3 m short of the start: only the task reward
        _, r, _, _, info = env.step(np.zeros(12))
        assert info["ref_clock"] == -1 and info["r_imi"] == 0.0 and r == pytest.approx(0.5 * info["r_task"])
    np.testing.assert_array_equal(obs[57:69], env.ref.q[0])  # frame +1 of clock -1 is s_0


@pytest.mark.parametrize("j", [0, 4, 9])
def test_hand_over_clock_starts_at_the_nearest_phase(make_wrapped, j):
    env = make_wrapped(**NO_RSI, handover=10)
    env.reset(seed=0, options={"height": 0.4, "x": 3.0})
    assert env.clock == -1
    _teleport(env, j, joint=0.01)  # near reference state j (not on it), inside the start distance
    d = env.distances(np.arange(11))
    assert int(np.argmin(d)) == j and env.handover_phase() == j
    # the step advances the physics first, then the clock starts at the phase nearest the new state
    _, _, _, _, info = env.step(env.buffer.arrays["actions"][8, j])
    assert info["ref_clock"] == int(np.argmin(env.distances(np.arange(11)))) and info["imitating"]


def test_hand_over_window_limits_the_phase(make_wrapped):
    env = make_wrapped(**NO_RSI, handover=3)
    env.reset(seed=0, options={"height": 0.4, "x": 3.0})
    _teleport(env, 20)
    assert env.handover_phase() <= 3


def test_early_termination_fires_past_the_bound_and_not_before(make_wrapped):
    env = make_wrapped(**NO_RSI, et_dist=0.3, et_rot=0.8)
    env.reset(seed=0, options={"height": 0.4, "x": 0.0})
    env.clock = 10
    for dx, fails in ((0.0, False), (0.29, False), (0.31, True), (-0.31, True)):
        _teleport(env, 10, dx=dx)
        assert env.tracking_failed() is fails, dx
    base = env.unwrapped
    for angle, fails in ((0.79, False), (0.81, True)):  # yaw the trunk by `angle` about z
        _teleport(env, 10)
        q = env.ref.quat[10]
        r = np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])
        mujoco.mju_mulQuat(base.data.qpos[3:7], r, q)
        mujoco.mj_forward(base.model, base.data)
        assert env.tracking_failed() is fails, angle
    # through step(): an open-loop replay 0.35 m behind the reference terminates on its first step ...
    env.reset(seed=0, options={"height": 0.4, "x": 0.0})
    base.data.qpos[0] -= 0.35
    mujoco.mj_forward(base.model, base.data)
    _, _, term, _, info = env.step(env.buffer.arrays["actions"][8, 0])
    assert term and info["tracking_failed"] and not any(info[k] for k in ("trunk_low", "overturned", "joint_limit"))
    # ... and not in evaluation (the env's own episode end)
    ev = make_wrapped(training=False)
    ev.reset(seed=0, options={"height": 0.4, "x": 0.0})
    ev.unwrapped.data.qpos[0] -= 0.35
    mujoco.mj_forward(ev.unwrapped.model, ev.unwrapped.data)
    _, _, term, _, info = ev.step(ev.buffer.arrays["actions"][8, 0])
    assert not term and not info["tracking_failed"]


def test_rsi_puts_the_robot_in_the_reference_state_with_the_clock_at_that_phase(make_wrapped):
    env = make_wrapped(rsi=True, rsi_prob=1.0)
    clocks = set()
    for s in range(10):
        obs, info = env.reset(seed=s, options={"height": 0.4, "x": 4.0})
        j = info["ref_clock"]
        assert 0 <= j < env.ref.last and j == env.clock
        clocks.add(j)
        base = env.unwrapped
        np.testing.assert_array_equal(base.data.qpos[7:19], env.ref.q[j])
        np.testing.assert_array_equal(base.data.qvel, env.ref.qvel[j])
        assert base.data.qpos[0] - base.current_task.near == pytest.approx(env.ref.pos[j, 0])
        assert all(v == pytest.approx(1.0, abs=1e-12) for v in env.imitation_terms().values())
        assert obs[55] == pytest.approx(j / env.ref.last) and obs[56] == 1.0
        np.testing.assert_array_equal(obs[57:69], env.ref.q[min(j + 1, env.ref.last)])
    assert len(clocks) >= 5
    # the default probability is 0.5; evaluation envs never start in a reference state
    default = make_wrapped()
    starts = [default.reset(seed=s, options={"x": 4.0})[1]["ref_clock"] >= 0 for s in range(60)]
    assert 0.3 < np.mean(starts) < 0.7
    _, info = make_wrapped(training=False, rsi=True, rsi_prob=1.0).reset(seed=0, options={"x": 4.0})
    assert info["ref_clock"] == -1


def test_evaluation_returns_the_task_reward(make_wrapped):
    env = make_wrapped(training=False, w_imi=0.75)
    env.reset(seed=0, options={"height": 0.4, "x": 0.0})
    for t in range(60):
        _, r, _, _, info = env.step(env.buffer.arrays["actions"][8, t])
        assert r == info["r_task"]
        if t < env.ref.last:
            assert info["r_imi"] == pytest.approx(1.0, abs=1e-12)


def test_observation_carries_future_frames_block_relative(make_wrapped):
    env = make_wrapped(**NO_RSI, future=[1, 5, 10])
    env.reset(seed=0, options={"height": 0.4, "x": 0.0})
    obs, *_ = env.step(env.buffer.arrays["actions"][8, 0])
    f, F = env.ref_features[8], env.ref.last
    for n, o in enumerate((1, 5, 10)):
        frame = obs[57 + 19 * n: 57 + 19 * (n + 1)]
        j = min(1 + o, F)
        np.testing.assert_array_equal(frame, np.concatenate([f.q[j], f.pos[j], f.quat[j]]))
    assert f.pos[0, 0] == pytest.approx(-0.5)  # block-relative: the stored start is 0.5 m before the near face


def test_feet_heights_are_relative_to_the_actual_block(make_wrapped):
    """On a 0.37 m block the 0.4 m stage's reference (its feet 0.4 m up on its block) is matched by a
    robot 3 cm lower in the same block-relative pose: the foot term stays 1, world heights would not."""
    env = make_wrapped(**NO_RSI)
    env.reset(seed=0, options={"height": 0.37, "x": 0.0})
    assert env.ref.height == pytest.approx(0.4)
    j = env.ref.last  # the first success state: all four feet on the block
    _teleport(env, j)
    env.unwrapped.data.qpos[2] -= 0.03
    mujoco.mj_forward(env.unwrapped.model, env.unwrapped.data)
    env.clock = j
    terms = env.imitation_terms()
    assert terms["r_ee"] == pytest.approx(1.0, abs=1e-9) and terms["r_root_pose"] < 1.0
    r = env.robot_features()
    np.testing.assert_allclose(r.feet[:, 2], env.ref_features[8].feet[j, :, 2], atol=1e-12)


def test_training_reset_options_fix_the_task_and_evaluation_keeps_the_envs(make_wrapped):
    env = make_wrapped(**NO_RSI, reset_height=0.4, reset_x=0.0)
    for s in range(3):
        _, info = env.reset(seed=s)
        assert info["height"] == 0.4 and info["x"] == 0.0 and info["ref_clock"] == 0
    ev = make_wrapped(training=False, reset_height=0.4, reset_x=0.0)
    assert len({round(ev.reset(seed=s)[1]["x"], 6) for s in range(3)}) == 3


def test_stages_restrict_the_references_to_the_listed_heights(make_wrapped):
    from bench.errors import UserError

    env = make_wrapped(**NO_RSI, stages=[0.3, 0.4])
    picked = {}
    for h in (0.0, 0.12, 0.3, 0.31, 0.4):
        _, info = env.reset(seed=0, options={"height": h, "x": 0.0})
        picked[h] = info["ref_height"]
    assert picked == {0.0: 0.3, 0.12: 0.3, 0.3: 0.3, 0.31: 0.4, 0.4: 0.4}
    _, info = make_wrapped(**NO_RSI).reset(seed=0, options={"height": 0.12, "x": 0.0})
    assert info["ref_height"] == pytest.approx(0.15)  # all nine: the buffer's rule
    with pytest.raises(UserError, match=r"'stages' names heights \[0.33\] that the buffer has no stage for"):
        make_wrapped(stages=[0.3, 0.33])
    with pytest.raises(UserError, match="'stages' is an imitation v2 option"):
        make_wrapped(imitation="v1", stages=[0.4])


def test_curriculum_approach_only_marks_episodes_started_inside_the_reference(make_wrapped):
    env = make_wrapped("LaikagoJumpUp-v1", curriculum_approach_only=True, rsi_prob=1.0)
    env.reset(seed=0, options={"height": 0.2, "x": 3.0})  # RSI: starts inside the reference
    assert env.started and env.unwrapped.curriculum.counts is False
    plain = make_wrapped("LaikagoJumpUp-v1", curriculum_approach_only=True, rsi=False)
    plain.reset(seed=0, options={"height": 0.2, "x": 0.0})  # on the spot: handed over at reset
    assert plain.started and plain.unwrapped.curriculum.counts is False
    plain.reset(seed=0, options={"height": 0.2, "x": 3.0})  # an approach: counts
    assert not plain.started and plain.unwrapped.curriculum.counts is True
    default = make_wrapped("LaikagoJumpUp-v1", rsi=False)
    default.reset(seed=0, options={"height": 0.2, "x": 0.0})
    assert default.started and default.unwrapped.curriculum.counts is True  # off by default
    ev = make_wrapped("LaikagoJumpUp-v1", training=False, curriculum_approach_only=True)
    ev.reset(seed=0, options={"height": 0.2, "x": 0.0})
    assert ev.unwrapped.curriculum.counts is True  # training only


def test_episode_after_truncates_training_episodes_only(make_wrapped):
    for training, n_steps in ((True, None), (False, 60)):
        env = make_wrapped(training=training, **NO_RSI, episode_after=3)
        env.reset(seed=0, options={"height": 0.4, "x": 0.0})
        F = env.ref.last
        for t in range(60):
            _, _, term, trunc, info = env.step(env.buffer.arrays["actions"][8, t])
            assert not term
            if trunc:
                break
        assert (t + 1, info["ref_clock"]) == ((F + 3, F + 3) if training else (n_steps, 60)) and trunc is training


def test_residual_replays_the_reference_with_zero_policy_action(make_wrapped):
    env = make_wrapped(**NO_RSI, residual=True)
    env.reset(seed=0, options={"height": 0.4, "x": 0.0})
    for _ in range(env.ref.last):
        _, _, term, _, info = env.step(np.zeros(12))
        assert info["r_imi"] == pytest.approx(1.0, abs=1e-12) and not term


def test_residual_scale_shrinks_the_policy_action_only_while_the_reference_runs(make_wrapped):
    env = make_wrapped(**NO_RSI, residual=True, residual_scale=0.1)
    sent, inner = [], env.env.step
    env.env.step = lambda a: (sent.append(np.array(a)), inner(a))[1]
    a = np.full(12, 0.5)
    env.reset(seed=0, options={"height": 0.4, "x": 0.0})  # on the spot: the clock starts at 0
    ref = env.ref.actions
    env.step(a)
    np.testing.assert_allclose(sent[-1], np.clip(ref[0] + 0.05, -1, 1), atol=1e-12)
    env.reset(seed=0, options={"height": 0.4, "x": 5.0})  # far from the block: approach, no reference
    assert env.clock == -1
    env.step(a)
    np.testing.assert_allclose(sent[-1], a, atol=1e-12)
    from bench.errors import UserError

    with pytest.raises(UserError, match="'residual_scale' must be > 0"):
        make_wrapped(residual=True, residual_scale=0.0)


@pytest.mark.parametrize("hp", [{}, {"residual": True, "future": [2]}, {"approach": "stop"}])
def test_env_checkers(make_wrapped, hp):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    gym_check(make_wrapped(noise=0.02, **hp), skip_render_check=True)
    sb3_check(make_wrapped(noise=0.02, **hp), warn=True)


@pytest.mark.parametrize("env_id", ["LaikagoJumpUp-v0", "LaikagoHurdle-v0"])
def test_committed_v1_manifests_rebuild_the_v1_wrapper_exactly(env_id):
    """Every committed cto-rl manifest (no 'imitation' key) rebuilds CTOImitation with the values it
    recorded (rsi, rsi_prob 0.9, motion_imitation's scales), as before v2 existed."""
    from bench.registry import get_algo, get_env

    entry = get_env(env_id)
    paths = sorted((REPO / "results" / "cto-rl").glob(f"**/{env_id}/cto-rl/seed*/manifest.json"))
    assert len(paths) >= 3
    for p in paths:
        hp = json.loads(p.read_text())["hyperparams"]
        assert "imitation" not in hp
        env = get_algo("cto-rl").wrap_env(entry.make(), hp, entry, training=False)
        assert type(env) is CTOImitation and env.observation_space.shape == (69,)
        want = {k: hp.get(k, getattr(ImitationParams(), k)) for k in ImitationParams.__dataclass_fields__}
        assert env.params == ImitationParams(**want) and isinstance(env.params.rsi, bool)
        env.close()
