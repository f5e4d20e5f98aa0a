"""imitation v2's ``approach: stop`` (bench.ctorl.approach): the approach reward toward the reference's
start state, the hand-over at the start spot at rest, the pass-the-spot termination; and the default
``approach: run`` leaves a fixed action sequence's observations and rewards bit-identical to the code
before the option (``data/v2_default_rollouts.npz``, written by :func:`rollouts` at main 36324ce)."""

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data" / "v2_default_rollouts.npz"
CASES = (  # (training, block x, residual, reset seed): hand-over at reset, an approach, evaluation
    (True, 0.0, True, 3), (True, 2.0, False, 5), (False, 0.0, True, 7))


def rollouts(make_wrapped, steps=60, **hp):
    """obs / reward / terminated / r_imi of a fixed action sequence per case, stacked (ends padded with nan)."""
    out = {}
    for c, (training, x, residual, seed) in enumerate(CASES):
        env = make_wrapped("LaikagoJumpUp-v1", training=training, residual=residual, **hp)
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed, options={"height": 0.2, "x": x})
        o, r, t, imi = [obs], [], [], []
        for _ in range(steps):
            obs, rew, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, 12))
            o.append(obs), r.append(rew), t.append(term), imi.append(info["r_imi"])
            if term or trunc:
                break
        pad = steps - len(r)
        out[f"obs{c}"] = np.pad(np.array(o, dtype=np.float64), ((0, pad), (0, 0)), constant_values=np.nan)
        out[f"rew{c}"] = np.pad(np.array(r), (0, pad), constant_values=np.nan)
        out[f"term{c}"] = np.pad(np.array(t, dtype=float), (0, pad), constant_values=np.nan)
        out[f"imi{c}"] = np.pad(np.array(imi), (0, pad), constant_values=np.nan)
    return out


@pytest.mark.slow
def test_default_approach_is_bit_identical_to_the_code_before_the_option(make_wrapped):
    want = np.load(DATA)
    for hp in ({}, {"approach": "run"}):
        got = rollouts(make_wrapped, **hp)
        assert sorted(got) == sorted(want.files)
        for k in want.files:
            np.testing.assert_array_equal(got[k], want[k], err_msg=f"{k} with {hp}")


STOP = {"approach": "stop", "rsi": False}


def _place(env, d, v=0.0, joint=0.0):
    """Robot in reference frame 0's state, trunk d m past the start spot, forward speed v m/s, joints offset."""
    import mujoco

    base, ref = env.unwrapped, env.ref
    base.data.qpos[:] = ref.qpos[0]
    base.data.qpos[0] = ref.pos[0, 0] + float(base.current_task.near) + d
    base.data.qpos[7:19] += joint
    base.data.qvel[:] = ref.qvel[0]
    base.data.qvel[0] = v
    mujoco.mj_forward(base.model, base.data)


def test_approach_reward_peaks_at_the_start_spot_at_rest(make_wrapped):
    env = make_wrapped(**STOP)
    env.reset(seed=0, options={"height": 0.4, "x": 3.0})
    at_rest = {}
    for d in (-3.0, -1.0, -0.3, -0.1, 0.0, 0.1, 0.3):
        _place(env, d)
        at_rest[d] = env.approach_reward()
    assert at_rest[0.0] == pytest.approx(1.0, abs=1e-12)
    assert at_rest[-3.0] < at_rest[-1.0] < at_rest[-0.3] < at_rest[-0.1] < 1.0 and at_rest[0.3] < at_rest[0.1] < 1.0
    _place(env, 0.0, v=2.6)  # running through the spot, as the recipe pilot's policy arrived
    assert env.approach_reward() < 1e-6
    _place(env, 0.0, joint=0.3)  # at rest, joints 0.3 rad off: the pose kernel lowers it
    assert 0.0 < env.approach_reward() < 0.9
    # far away, running is not penalised: the same reward at 2.6 m/s as at rest 3 m short
    _place(env, -3.0, v=2.6)
    assert env.approach_reward() == pytest.approx(at_rest[-3.0], rel=1e-6)
    # paid in place of r_imi while the clock waits: w r_app + (1 - w) r_task, training only
    _place(env, -1.0)
    _, r, term, _, info = env.step(np.zeros(12))
    assert info["ref_clock"] == -1 and info["r_imi"] == 0.0 and 0.0 < info["r_approach"] <= 1.0 and not term
    assert r == pytest.approx(0.5 * info["r_approach"] + 0.5 * info["r_task"], abs=1e-12)
    # approach_task false: only w r_app while approaching (the task reward's forward speed earns nothing)
    alone = make_wrapped(**STOP, approach_task=False, w_imi=0.4)
    alone.reset(seed=0, options={"height": 0.4, "x": 3.0})
    _place(alone, -1.0, v=2.6)
    _, r, _, _, info = alone.step(np.zeros(12))
    assert info["ref_clock"] == -1 and info["r_task"] != 0.0 and r == pytest.approx(0.4 * info["r_approach"], abs=1e-12)


def test_bonus_shape_never_pays_less_nearer_the_spot(make_wrapped):
    import math

    gate, bonus = make_wrapped(**STOP), make_wrapped(**STOP, stop_shape="bonus", stop_scale=3.0)
    for env in (gate, bonus):
        env.reset(seed=0, options={"height": 0.4, "x": 3.0})
    walk = {}  # walking at 0.6 m/s, joints 0.2 rad off frame 0: neither at rest nor in pose
    for name, env in (("gate", gate), ("bonus", bonus)):
        walk[name] = []
        for d in (-2.0, -1.0, -0.7, -0.5, -0.3, -0.1, 0.0):
            _place(env, d, v=0.6, joint=0.2)
            walk[name].append(env.approach_reward())
    assert walk["gate"][2] > walk["gate"][4]  # the valley: 0.7 m short pays more than 0.3 m short
    assert all(a < b for a, b in zip(walk["bonus"], walk["bonus"][1:]))  # bonus: rises all the way in
    _place(bonus, 0.0)
    assert bonus.approach_reward() == pytest.approx(1.0, abs=1e-12)  # at the spot, at rest, in pose
    _place(bonus, -2.0, v=2.6)
    assert bonus.approach_reward() == pytest.approx(0.5 * math.exp(-2.0 / 3.0), rel=1e-3)  # far: half of g


def test_hand_over_fires_at_the_spot_at_rest_and_not_while_running_through(make_wrapped):
    env = make_wrapped(**STOP, stop_tol=0.1, stop_speed=0.3)
    obs, info = env.reset(seed=0, options={"height": 0.4, "x": 0.0})  # the env starts at the spot, at rest
    assert info["ref_clock"] == 0 and info["imitating"]
    env.reset(seed=0, options={"height": 0.4, "x": 3.0})
    assert env.clock == -1
    _place(env, -0.06, v=2.6)  # running: crosses the spot within one step, never at rest
    _, _, term, _, info = env.step(np.zeros(12))
    assert info["ref_clock"] == -1 and not info["imitating"]
    # the default approach hands over the running robot there
    run = make_wrapped(rsi=False)
    run.reset(seed=0, options={"height": 0.4, "x": 3.0})
    _place(run, -0.06, v=2.6)
    assert run.step(np.zeros(12))[4]["imitating"]
    # at the spot (inside the tolerance), standing at rest: the hand-over fires at the nearest phase
    _place(env, -0.05)
    _, _, _, _, info = env.step(np.zeros(12))
    assert info["imitating"] and 0 <= info["ref_clock"] <= 10 and "r_approach" not in info
    # outside the tolerance at rest, or inside it moving faster than stop_speed: no hand-over
    for d, v in ((-0.2, 0.0), (-0.05, 0.5)):
        env.reset(seed=0, options={"height": 0.4, "x": 3.0})
        _place(env, d, v=v)
        env._hand_over()
        assert env.clock == -1, (d, v)


def test_running_past_the_spot_ends_training_episodes_only(make_wrapped):
    for training in (True, False):
        env = make_wrapped(**STOP, training=training, stop_tol=0.1)
        env.reset(seed=0, options={"height": 0.4, "x": 3.0})
        _place(env, -0.05, v=2.6)  # crosses into the tolerance, too fast to hand over: not yet past
        _, _, term, _, info = env.step(np.zeros(12))
        assert not info["passed_start"] and not term and info["ref_clock"] == -1
        _place(env, 0.12, v=2.6)
        _, r, term, _, info = env.step(np.zeros(12))
        assert info["passed_start"] and info["ref_clock"] == -1
        assert term is training and info["tracking_failed"] is training
        if not training:
            assert r == info["r_task"]


@pytest.mark.parametrize("hp, msg", [
    ({"approach": "walk"}, "'approach' must be one of run, stop"),
    ({"approach": "stop", "stop_tol": 0.0}, "'stop_tol' must be a finite number > 0"),
    ({"approach": "stop", "stop_speed": -0.3}, "'stop_speed' must be a finite number > 0"),
    ({"stop_near": 0.3}, "'stop_near' applies only with approach: stop"),
    ({"approach_task": False}, "'approach_task' applies only with approach: stop"),
    ({"approach": "stop", "stop_shape": "ramp"}, "'stop_shape' must be one of gate, bonus"),
    ({"stop_shape": "bonus"}, "'stop_shape' applies only with approach: stop"),
    ({"imitation": "v1", "approach": "stop"}, "'approach' is an imitation v2 option"),
])
def test_approach_hyperparameters_are_range_checked(hp, msg):
    from bench.ctorl import validate
    from bench.config import resolve_hyperparams
    from bench.errors import UserError
    from bench.registry import get_env

    with pytest.raises(UserError, match=msg):  # resolving runs the validator, before anything is written
        resolve_hyperparams("cto-rl", "LaikagoJumpUp-v1", overrides=hp)
    ok = resolve_hyperparams("cto-rl", "LaikagoJumpUp-v1", overrides={"approach": "stop", "stop_tol": 0.05})
    validate(ok, get_env("LaikagoJumpUp-v1"))
    assert ok["approach"] == "stop" and ok["stop_tol"] == 0.05


def test_committed_v2_manifests_rebuild_their_approach():
    """The recipe pilot's manifest (before the option) rebuilds approach run; the stop pilot's rebuilds stop."""
    import json

    from bench.registry import get_algo, get_env

    repo, entry = Path(__file__).parents[2], get_env("LaikagoJumpUp-v1")
    for pilot, want in (("pilot-recipe", "run"), ("pilot-stopjump", "stop")):
        man = repo / "results" / "cto-rl-v2" / pilot / "LaikagoJumpUp-v1" / "cto-rl" / "seed0" / "manifest.json"
        hp = json.loads(man.read_text())["hyperparams"]
        assert ("approach" in hp) is (want == "stop")
        env = get_algo("cto-rl").wrap_env(entry.make(), hp, entry, training=False)
        assert env.params.approach == want and env.params.residual and env.params.stop_tol == 0.1
        env.close()
