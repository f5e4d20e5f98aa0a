"""Physics tests for the Laikago model and the task termination logic."""

import time

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs  # noqa: F401
from envs.laikago import BLOCK_GAP, TermParams, Task, step_terms

ID = "LaikagoHurdle-v0"


def make(**kw):
    kw.setdefault("reset_noise_scale", 0.0)
    return gym.make(ID, **kw)


def block_penetration(model, data) -> float:
    """Deepest penetration (m, >= 0) of any contact involving the block."""
    gid = model.geom("block").id
    depth = 0.0
    for c in data.contact[: data.ncon]:
        if gid in (c.geom1, c.geom2):
            depth = max(depth, -c.dist)
    return depth


def block_contacts(model, data) -> int:
    gid = model.geom("block").id
    return sum(gid in (c.geom1, c.geom2) for c in data.contact[: data.ncon])


def test_model_numbers():
    env = make()
    m = env.unwrapped.model
    assert m.opt.timestep == 0.002
    assert sum(m.body_mass) == pytest.approx(25.433, abs=1e-3)  # description B total
    assert m.nu == 12
    ids = [m.actuator(i).id for i in range(12)]
    hip = [i for i in ids if "hip" in m.actuator(i).name]
    assert np.allclose(m.actuator_forcerange[hip], [-20, 20])
    rest = [i for i in ids if i not in hip]
    assert np.allclose(m.actuator_forcerange[rest], [-55, 55])
    assert np.allclose(m.actuator_gainprm[:, 0], 220)


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_stands_five_seconds_with_zero_action(noise):
    env = make(reset_noise_scale=noise)
    env.reset(seed=4, options={"height": 0.0, "x": 5.0})
    nominal = env.unwrapped.init_qpos[2]
    steps = int(round(5.0 / env.unwrapped.dt))
    zs = []
    for _ in range(steps):
        _, _, term, trunc, info = env.step(np.zeros(12))
        assert not term and not trunc
        zs.append(info["trunk_height"])
    zs = np.array(zs)
    assert np.all(np.abs(zs - nominal) < 0.03), (zs.min(), zs.max(), nominal)
    assert abs(info["x_position"]) < 0.05 and info["up_z"] > 0.99


@pytest.mark.parametrize("axis,angle", [((1, 0, 0), 100), ((1, 0, 0), -180), ((0, 1, 0), 90)])
def test_tipped_over_robot_is_detected(axis, angle):
    env = make()
    env.reset(seed=0, options={"height": 0.0, "x": 5.0})
    b = env.unwrapped
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array(axis, float), np.deg2rad(angle))
    b.data.qpos[3:7] = quat
    b.data.qpos[2] = 0.35
    mujoco.mj_forward(b.model, b.data)
    _, _, term, _, info = env.step(np.zeros(12))
    assert term and info["overturned"] and not info["is_success"]


def test_upright_tilt_is_not_overturned():
    env = make()
    env.reset(seed=0, options={"height": 0.0, "x": 5.0})
    b = env.unwrapped
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array([0, 1.0, 0]), np.deg2rad(-30))  # nose up 30 deg
    b.data.qpos[3:7] = quat
    b.data.qpos[2] = 0.6
    mujoco.mj_forward(b.model, b.data)
    _, _, term, _, info = env.step(np.zeros(12))
    assert not info["overturned"]


@pytest.mark.parametrize("h", [0.1, 0.25, 0.4])
def test_block_is_solid_when_pushed_into(h):
    """A 80 N forward push drives the robot into the block; nothing goes through."""
    env = make()
    env.reset(seed=0, options={"height": h, "x": 0.0})
    b = env.unwrapped
    near = b.current_task.near
    tid = b.model.body("trunk").id
    touched, deepest, front = 0, 0.0, -np.inf
    for _ in range(70):
        b.data.xfrc_applied[tid, 0] = 80.0
        _, _, term, _, info = env.step(np.zeros(12))
        touched += block_contacts(b.model, b.data)
        deepest = max(deepest, block_penetration(b.model, b.data))
        front = max(front, b.data.qpos[0] + 0.2808)
        feet = b.data.sensordata[4:16].reshape(4, 3)
        inside = (feet[:, 0] > near + 0.03) & (feet[:, 2] < h - 0.03)
        assert not inside.any(), feet
        if term:
            break
    assert touched > 0
    assert deepest < 0.02
    if h == 0.4:  # taller than the trunk's belly: the trunk is stopped at the face
        assert front < near + 0.02


def test_height_zero_means_no_block():
    """Standing where a block would be: no contact, the robot just stands."""
    env = make()
    env.reset(seed=0, options={"height": 0.0, "x": 0.0})
    b = env.unwrapped
    b.data.qpos[0] = b.current_task.near + 0.3
    mujoco.mj_forward(b.model, b.data)
    for _ in range(30):
        _, _, term, _, info = env.step(np.zeros(12))
        assert block_contacts(b.model, b.data) == 0 and not term
    assert abs(info["trunk_height"] - b.init_qpos[2]) < 0.03
    assert b.data.qpos[0] > BLOCK_GAP


def test_collapsed_robot_trunk_low_is_detected():
    env = make()
    env.reset(seed=0, options={"height": 0.0, "x": 5.0})
    m = env.unwrapped.model
    m.actuator_gainprm[:, 0] = 0.0  # motors off: the legs fold
    m.actuator_biasprm[:, 1:3] = 0.0
    for _ in range(150):
        _, _, term, _, info = env.step(np.zeros(12))
        if term:
            break
    assert term and info["trunk_low"]


def test_trunk_low_is_relative_to_the_block_top():
    p = TermParams(1.0, 0.01, 0.5, 0.3, 0.12, 0.1, 100.0, 0.03)
    t = Task("hurdle", 0.3, 0.0, 0.6)
    qpos = np.zeros(19)
    qpos[3] = 1.0
    qpos[7:] = np.tile([0, 0.67, -1.25], 4)
    qv, sd, a = np.zeros(18), np.zeros(16), np.zeros(12)
    qpos[0], qpos[2] = t.near + 0.3, 0.3 + 0.05  # over the block, 5 cm above its top
    assert step_terms(np.asarray(0.0), qpos, qv, sd, a, t, p)["trunk_low"]
    qpos[0] = t.near - 0.5  # the same height over the floor is fine
    assert not step_terms(np.asarray(0.0), qpos, qv, sd, a, t, p)["trunk_low"]


def test_joint_limit_violation_is_detected():
    env = make()
    env.reset(seed=0, options={"height": 0.0, "x": 5.0})
    b = env.unwrapped
    dof = b.model.jnt_dofadr[b.model.joint("FR_calf_joint").id]
    b.data.qfrc_applied[dof] = 300.0  # forces the knee past its -0.61 rad stop
    for _ in range(10):
        _, _, term, _, info = env.step(np.zeros(12))
        if term:
            break
    assert term and info["joint_limit"]


@pytest.mark.slow
def test_random_actions_100k_steps_no_nan_or_explosion():
    env = gym.make(ID)  # TimeLimit included
    env.action_space.seed(0)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    b = env.unwrapped
    n_steps, episodes, unstable, max_speed, max_z = 100_000, 0, 0, 0.0, 0.0
    scale = 1.0
    acts = rng.uniform(-1, 1, (n_steps, 12))
    t0 = time.time()
    for i in range(n_steps):
        obs, r, term, trunc, info = env.step(acts[i] * scale)
        if term or trunc:
            assert np.all(np.isfinite(obs)) and np.isfinite(r)
            unstable += info["unstable"]
            max_speed = max(max_speed, float(np.abs(b.data.qvel).max()))
            max_z = max(max_z, info["trunk_height"])
            episodes += 1
            scale = rng.choice([0.1, 0.3, 1.0])  # calm and violent policies
            obs, _ = env.reset()
    wall = time.time() - t0
    assert np.all(np.isfinite(obs))
    assert unstable == 0
    assert max_speed < 100 and max_z < 2.0
    print(f"100k random steps: {episodes} episodes, {n_steps / wall:.0f} steps/s, max |qvel| at ends {max_speed:.1f}")


def _place_standing(env, x, z_support):
    b = env.unwrapped
    b.data.qpos[:] = b.init_qpos
    b.data.qpos[0] = x
    b.data.qpos[2] = b.init_qpos[2] + z_support
    b.data.qvel[:] = 0
    mujoco.mj_forward(b.model, b.data)


def test_jump_up_success_needs_all_feet_on_the_block_top():
    env = gym.make("LaikagoJumpUp-v0", reset_noise_scale=0.0)
    env.reset(seed=0, options={"height": 0.3, "x": 1.0})
    t = env.unwrapped.current_task
    _place_standing(env, t.near + 2.1, 0.3)  # standing on top, 2.1 m past the edge
    _, _, term, _, info = env.step(np.zeros(12))
    assert info["is_success"] and not term
    env.reset(seed=0, options={"height": 0.3, "x": 1.0})
    _place_standing(env, t.far + 0.6, 0.0)  # past the edge, but on the floor behind the block
    _, _, _, _, info = env.step(np.zeros(12))
    assert not info["is_success"]
    env.reset(seed=0, options={"height": 0.3, "x": 1.0})
    _place_standing(env, t.near + 1.0, 0.3)  # on top but not yet 2 m in
    _, _, _, _, info = env.step(np.zeros(12))
    assert not info["is_success"]


def test_hurdle_success_two_metres_past_far_face():
    env = gym.make("LaikagoHurdle-v0", reset_noise_scale=0.0)
    env.reset(seed=0, options={"height": 0.3, "x": 1.0})
    t = env.unwrapped.current_task
    _place_standing(env, t.far + 1.9, 0.0)
    _, _, _, _, info = env.step(np.zeros(12))
    assert not info["is_success"]
    _place_standing(env, t.far + 2.05, 0.0)
    _, _, _, _, info = env.step(np.zeros(12))
    assert info["is_success"]
    _place_standing(env, t.far + 1.0, 0.0)  # latched: stays a success
    _, _, _, _, info = env.step(np.zeros(12))
    assert info["is_success"]


@pytest.mark.parametrize("h,x", [(0.4, 0.0), (0.05, 3.0), (0.3, 9.0)])
def test_resized_block_collides_like_a_compiled_one(h, x):
    """apply_block (runtime resize + BVH refit) == compiling the block in the XML."""
    from envs.laikago import ASSET_PATH, HURDLE_WIDTH, apply_block, standing_qpos

    t = Task("hurdle", h, x, HURDLE_WIDTH)
    xml = ASSET_PATH.read_text().replace(
        'size="0.3 5 0.1" pos="0.8 0 0.1"',
        f'size="{t.width / 2!r} 5 {h / 2!r}" pos="{t.near + t.width / 2!r} 0 {h / 2!r}"',
    )
    compiled = mujoco.MjModel.from_xml_string(xml)
    resized = mujoco.MjModel.from_xml_path(str(ASSET_PATH))
    apply_block(resized, t)
    q0 = standing_qpos(resized)
    for dx in (-0.3, -0.2, -0.1, 0.0, 0.2):
        out = []
        for m in (compiled, resized):
            d = mujoco.MjData(m)
            d.qpos[:] = q0
            d.qpos[0] = t.near + dx
            mujoco.mj_forward(m, d)
            out.append(sorted((c.geom1, c.geom2, round(c.dist, 9)) for c in d.contact[: d.ncon]))
        assert out[0] == out[1]


def test_mjcf_asset_matches_its_generator(tmp_path):
    import importlib.util

    from envs.laikago import ASSET_PATH

    gen = ASSET_PATH.parents[1] / "tools" / "make_laikago_xml.py"
    spec = importlib.util.spec_from_file_location("make_laikago_xml", gen)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.OUT = tmp_path / "laikago.xml"
    mod.main()
    assert mod.OUT.read_text() == ASSET_PATH.read_text(), "rerun envs/tools/make_laikago_xml.py"
