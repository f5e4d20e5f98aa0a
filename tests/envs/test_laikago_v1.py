"""LaikagoJumpUp-v1 / LaikagoHurdle-v1 (issue 28): physics settings, the scalar step terms,
the training aids, and bench's train-only env kwargs (aids never reach an evaluation env)."""

import mujoco
import gymnasium as gym
import numpy as np
import pytest

import envs
from envs.laikago import FOOT_RADIUS, LEGS, Task, step_terms
from envs.laikago.aids import Aids, Curriculum
from envs.laikago.terms import step_terms_one

V1 = ("LaikagoJumpUp-v1", "LaikagoHurdle-v1")
AIDS = {"success_end_steps": 3, "success_bonus": 5.0, "x_curriculum": [1.0, 2.0], "height_levels": 4}


def test_v1_timestep_substeps_and_contact_time_constant():
    for env_id in V1:
        u = gym.make(env_id).unwrapped
        assert (u.model.opt.timestep, u.frame_skip) == (0.005, 6)
        assert u.dt == pytest.approx(0.03) and u.params.dt == u.dt
        assert np.all(u.model.geom_solref[:, 0] == 0.01)  # 2 x dt
        assert gym.spec(env_id).max_episode_steps == 600
    u0 = gym.make("LaikagoJumpUp-v0").unwrapped  # v0 keeps the MJCF's settings
    assert (u0.model.opt.timestep, u0.frame_skip) == (0.002, 15)
    assert np.all(u0.model.geom_solref[:, 0] == 0.004)


def _stand(env_id: str, seconds: float = 5.0) -> tuple[np.ndarray, float]:
    env = gym.make(env_id, reset_noise_scale=0.0)
    env.reset(seed=0, options={"height": 0.0, "x": 5.0})
    u = env.unwrapped
    z = []
    for _ in range(int(round(seconds / u.dt))):
        _, _, term, trunc, _ = env.step(np.zeros(12))
        assert not term and not trunc
        z.append(u.data.qpos[2])
    feet = min(u.data.site(f"{leg}_foot").xpos[2] for leg in LEGS) - FOOT_RADIUS
    return np.array(z), float(feet)


def test_v1_standing_settles_like_v0_and_feet_barely_penetrate():
    z1, feet1 = _stand("LaikagoHurdle-v1")
    z0, _ = _stand("LaikagoHurdle-v0")
    assert np.ptp(z1[-34:]) < 1e-3  # the last second moves less than 1 mm
    assert abs(z1[-1] - z0[-1]) < 2e-3  # stands within 2 mm of v0 (measured 0.6 mm lower)
    assert -2e-3 < feet1 < 1e-3  # resting feet sink less than 2 mm into the floor


def _teleport_past_block(env, extra: float = 2.1) -> None:
    """Put the robot (standing) past the success line of its task."""
    u = env.unwrapped
    t = u.current_task
    u.data.qpos[0] = (t.far if t.kind == "hurdle" else t.near) + extra
    if t.kind == "jump_up":
        u.data.qpos[2] += t.height + 0.005
    mujoco.mj_forward(u.model, u.data)


@pytest.mark.parametrize("env_id", V1)
def test_scalar_terms_equal_batched_bit_for_bit(env_id):
    env = gym.make(env_id)
    u = env.unwrapped
    rng = np.random.default_rng(1)
    seen_success = 0
    for episode in range(6):
        env.reset(seed=episode, options={"height": float(rng.uniform(0, 0.4)), "x": 0.0})
        if episode % 2:
            _teleport_past_block(env)
        for _ in range(40):
            a = np.clip(rng.normal(0, 0.5, 12), -1, 1)
            xb = u.data.qpos[0]
            _, _, term, trunc, _ = env.step(a)
            args = (u.data.qpos, u.data.qvel, u.data.sensordata, a, u.current_task, u.params)
            batched, one = step_terms(np.asarray(xb), *args), step_terms_one(float(xb), *args)
            assert batched.keys() == one.keys()
            for k, v in batched.items():
                assert np.asarray(v).item() == one[k], k
            seen_success += bool(one["success"])
            if term or trunc:
                break
    assert seen_success > 0  # the success branch was compared too


@pytest.mark.parametrize("env_id", V1)
def test_success_end_truncates_n_steps_after_success_with_one_bonus(env_id):
    env = gym.make(env_id, reset_noise_scale=0.0, success_end_steps=3, success_bonus=5.0)
    env.reset(seed=0, options={"height": 0.1, "x": 0.0})
    _teleport_past_block(env)
    out = [env.step(np.zeros(12)) for _ in range(4)]
    assert [o[4]["is_success"] for o in out] == [True] * 4
    assert [o[4]["reward_success"] for o in out] == [5.0, 0.0, 0.0, 0.0]
    assert [o[3] for o in out] == [False, False, False, True]  # truncated 3 steps after the success step
    assert not any(o[2] for o in out)  # ended by truncation: the value after it is bootstrapped
    info = out[0][4]
    assert out[0][1] == pytest.approx(info["reward_forward"] + info["reward_ctrl"] + info["reward_orientation"] + 5.0)
    plain = gym.make(env_id, reset_noise_scale=0.0)  # without the aid: no end, no bonus
    plain.reset(seed=0, options={"height": 0.1, "x": 0.0})
    _teleport_past_block(plain)
    for _ in range(10):
        _, _, term, trunc, info = plain.step(np.zeros(12))
        assert info["is_success"] and not term and not trunc and "reward_success" not in info


def _episode(env, succeed: bool) -> None:
    env.reset()
    if succeed:
        _teleport_past_block(env)
    _, _, _, _, info = env.step(np.zeros(12))
    assert info["is_success"] == succeed


def _max_sampled(env, key: str, n: int = 30) -> float:
    """Largest task parameter over ``n`` resets without steps (these do not move the curricula)."""
    return max(env.reset()[1][key] for _ in range(n))


def test_height_levels_go_up_on_success_down_on_failure_within_bounds():
    env = gym.make("LaikagoHurdle-v1", height_levels=4)
    u = env.unwrapped
    env.reset(seed=0)
    assert u.curriculum.level == 1 and 0.05 < _max_sampled(env, "height") <= 0.1
    levels = []
    for succeed in (True, True, True, True, False, False, False, False, False):
        _episode(env, succeed)
        env.reset()  # the outcome counts at the next reset
        levels.append(u.curriculum.level)
    assert levels == [2, 3, 4, 4, 3, 2, 1, 1, 1]
    _episode(env, True)
    env.reset()
    assert u.curriculum.level == 2 and 0.1 < _max_sampled(env, "height") <= 0.2


def test_distance_curriculum_range_grows_with_successes_only():
    env = gym.make("LaikagoJumpUp-v1", x_curriculum=[1.0, 4.0])
    u = env.unwrapped
    env.reset(seed=0)
    assert u.curriculum.x_range() == (0.0, 1.0) and _max_sampled(env, "x") <= 1.0
    ranges = []
    for succeed in (False, True, False, True, True):
        _episode(env, succeed)
        env.reset()
        ranges.append(u.curriculum.x_range())
    assert ranges == [(0.0, 1.0), (0.0, 5.0), (0.0, 5.0), (0.0, 9.0), (0.0, 10.0)]
    assert 5.0 < _max_sampled(env, "x") <= 10.0


def test_an_episode_a_wrapper_marks_uncounted_does_not_move_the_curricula():
    env = gym.make("LaikagoJumpUp-v1", x_curriculum=[1.0, 4.0], height_levels=4)
    u = env.unwrapped
    env.reset(seed=0)
    _teleport_past_block(env)
    u.curriculum.counts = False  # as cto-rl's curriculum_approach_only marks an episode started by RSI
    assert env.step(np.zeros(12))[4]["is_success"]
    env.reset()
    assert (u.curriculum.x_max, u.curriculum.level, u.curriculum.counts) == (1.0, 1, True)
    _episode(env, True)  # the next success counts again
    env.reset()
    assert (u.curriculum.x_max, u.curriculum.level) == (5.0, 2)


def test_reset_options_and_fixed_values_win_over_the_curricula():
    env = gym.make("LaikagoJumpUp-v1", height_levels=8, x_curriculum=[0.5, 0.0])
    assert env.reset(seed=0, options={"height": 0.4, "x": 9.0})[1]["height"] == 0.4
    assert env.reset(options={"height": 0.4, "x": 9.0})[1]["x"] == 9.0
    fixed = gym.make("LaikagoJumpUp-v1", height_levels=8, height=0.35)
    assert fixed.reset(seed=0)[1]["height"] == 0.35


def test_aids_default_off_and_bad_values_rejected():
    for env_id in envs.ENV_IDS:
        u = gym.make(env_id).unwrapped
        assert u.aids == Aids() and not u.aids.active
        assert u.curriculum.height_range() == (0.0, 0.4) and u.curriculum.x_range() == (0.0, 10.0)
    for kwargs, message in [
        ({"height_levels": 0}, "'height_levels' must be an integer >= 1, got 0"),
        ({"height_levels": 4, "height_start_level": 5}, "must be <= height_levels (4), got 5"),
        ({"x_curriculum": [1.0]}, "'x_curriculum' must be [x0, dx]"),
        ({"success_bonus": -1.0}, "'success_bonus' must be a finite number >= 0"),
        ({"success_end_steps": 2.5}, "'success_end_steps' must be an integer >= 0"),
    ]:
        with pytest.raises(ValueError, match=None) as exc:
            gym.make("LaikagoHurdle-v1", **kwargs)
        assert message in str(exc.value)
    with pytest.raises(ValueError, match="unknown training aid 'levels'"):
        Aids.from_kwargs(levels=3)


def test_curriculum_state_is_per_env_instance():
    a = Curriculum(Aids(height_levels=2), (0.0, 0.4), (0.0, 10.0))
    b = Curriculum(Aids(height_levels=2), (0.0, 0.4), (0.0, 10.0))
    a.end_episode(success=True)
    assert (a.level, a.height_range()) == (2, (0.0, 0.4)) and (b.level, b.height_range()) == (1, (0.0, 0.2))


# ------------------------------------------------------------------ bench: train-only env kwargs
def _hp(env_id: str, train_env_kwargs):
    from bench.config import resolve_hyperparams

    return resolve_hyperparams("ppo", env_id, overrides={"n_envs": 2, "train_env_kwargs": train_env_kwargs})


def test_train_env_kwargs_reach_training_envs_only(tmp_path):
    from bench.registry import get_algo, get_env
    from bench.vecenv import make_eval_env, make_train_env

    entry, algo = get_env("LaikagoJumpUp-v1"), get_algo("ppo")
    hp = _hp("LaikagoJumpUp-v1", AIDS)
    assert hp["train_env_kwargs"] == AIDS
    train = make_train_env(entry, algo, hp, tmp_path, resume=False)
    want = Aids.from_kwargs(**AIDS)
    assert [e.unwrapped.aids for e in train.envs] == [want, want]
    assert make_eval_env(entry, algo, hp).envs[0].unwrapped.aids == Aids()


class _Standing:
    """A policy that always sends the standing pose; SB3's predict signature (state for recurrent
    policies, which bench.evaluate passes)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(12), None


def test_bench_evaluate_episodes_run_seed_000s_task_without_aids():
    """A run trained with a distance curriculum stuck at x_max = 0 and the end-after-success
    aid is evaluated on x ~ U[0, 10] with full-length episodes (bench.evaluate.run_episodes)."""
    from bench.evaluate import LoadedRun, run_episodes

    hp = _hp("LaikagoJumpUp-v1", {"x_curriculum": [0.0, 0.0], "height_levels": 8})
    run = LoadedRun(None, {"env": "LaikagoJumpUp-v1", "algo": "ppo", "hyperparams": hp}, _Standing())
    rows = run_episodes(run, 3)
    assert max(r["x"] for r in rows) > 1.0 and max(r["height"] for r in rows) > 0.05
    assert [r["length"] for r in rows] == [600, 600, 600]


def test_train_env_kwargs_errors_are_one_line():
    from bench.errors import UserError

    with pytest.raises(UserError) as exc:
        _hp("LaikagoJumpUp-v1", {"height_levels": 0})
    assert str(exc.value) == ("hyperparameter 'train_env_kwargs' for LaikagoJumpUp-v1: training aid "
                              "'height_levels' must be an integer >= 1, got 0")
    with pytest.raises(UserError, match="unknown training aid 'bonus'"):
        _hp("LaikagoJumpUp-v1", {"bonus": 1.0})
    with pytest.raises(UserError) as exc:
        _hp("LaikagoJumpUp-v0", {"success_bonus": 1.0})
    assert "not supported by LaikagoJumpUp-v0" in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(UserError, match="'train_env_kwargs' .* must be dict or null"):
        _hp("LaikagoJumpUp-v1", [1, 2])


def test_v1_presets_equal_v0s_for_both_methods_and_the_pilot_grid_adds_the_aids():
    from bench.config import resolve_hyperparams
    from bench.grid.spec import load_grid

    for task in ("JumpUp", "Hurdle"):
        v0, v1 = (resolve_hyperparams("ppo", f"Laikago{task}-{v}") for v in ("v0", "v1"))
        assert v1 == v0 and v1["n_envs"] == 16 and v1["train_env_kwargs"] is None
        cto = resolve_hyperparams("cto-rl", f"Laikago{task}-v1")
        assert {k: cto[k] for k in v1} == v1  # cto-rl: the same PPO settings (+ its wrapper's keys)
    (spec,) = load_grid("cto-rl-v2-pilot").specs("x")
    assert (spec.env, spec.algo, spec.seed, spec.timesteps) == ("LaikagoJumpUp-v1", "ppo", 0, 2_000_000)
    hp = resolve_hyperparams(spec.algo, spec.env, spec.preset, None, spec.overrides)
    assert Aids.from_kwargs(**hp["train_env_kwargs"]) == Aids(10, 20.0, (1.0, 0.5), 8, 1)
