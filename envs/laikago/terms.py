"""Reward, termination and success as a pure function of the simulator state,
shared by ``LaikagoEnv.step`` and the batched :class:`~envs.laikago.rollout.OpenLoopRollout`."""

from __future__ import annotations

import numpy as np

from envs.laikago.spec import _JOINT_RANGE, _SENS_FOOT, FOOT_RADIUS, SUCCESS_DISTANCE, Task, TermParams


def _sum_last(x: np.ndarray) -> np.ndarray:
    """Sum over the last axis in a fixed left-to-right order (bit-stable
    whatever the batch shape, unlike np.sum's pairwise/SIMD paths)."""
    out = x[..., 0].copy()
    for i in range(1, x.shape[-1]):
        out = out + x[..., i]
    return out


def step_terms(
    x_before: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    sensordata: np.ndarray,
    action: np.ndarray,
    task: Task,
    p: TermParams,
) -> dict[str, np.ndarray]:
    """Reward terms, termination and success for one control step.

    All inputs may carry any leading batch shape: ``x_before`` (...),
    ``qpos`` (..., 19), ``qvel`` (..., 18), ``sensordata`` (..., 16, as left by the last
    ``mj_step`` of the control step), ``action`` (..., 12, clipped).
    Only + - * / and comparisons are used, so scalar and batched calls agree
    bit for bit.
    """
    x = qpos[..., 0]
    z = qpos[..., 2]
    qx, qy, qz = qpos[..., 4], qpos[..., 5], qpos[..., 6]  # quaternion (w, x, y, z) at 3:7
    # forward velocity: trunk x displacement over the control step
    x_velocity = (x - x_before) / p.dt
    reward_forward = p.forward_reward_weight * x_velocity
    reward_ctrl = -p.ctrl_cost_weight * _sum_last(action * action)
    # deviation from the standing orientation (identity): 2 (1 - cos theta)
    # = 4 sin^2(theta / 2), theta = rotation angle of the trunk; ~theta^2
    orientation_error = 4.0 * (qx * qx + qy * qy + qz * qz)
    reward_orientation = -p.orientation_cost_weight * orientation_error
    reward = reward_forward + reward_ctrl + reward_orientation

    # trunk up-vector z (R[2, 2]); overturned / rolled when below min_up_z
    up_z = 1.0 - 2.0 * (qx * qx + qy * qy)
    overturned = up_z < p.min_up_z
    over_block = (x >= task.near) & (x <= task.far)
    support = np.where(over_block, task.height, 0.0)
    trunk_low = (z - support) < p.min_trunk_height
    q = qpos[..., 7:19]
    lo, hi = _JOINT_RANGE[:, 0], _JOINT_RANGE[:, 1]
    violation = np.maximum(np.maximum(lo - q, q - hi), 0.0)
    joint_limit = np.any(violation > p.joint_limit_tolerance, axis=-1)
    # simulation blow-up: non-finite state or a speed no robot can reach
    finite = np.all(np.isfinite(qpos), axis=-1) & np.all(np.isfinite(qvel), axis=-1)
    nonfinite = ~finite | np.any(np.abs(qvel) > p.max_speed, axis=-1)
    terminated = overturned | trunk_low | joint_limit | nonfinite

    if task.kind == "hurdle":
        success = x >= task.far + SUCCESS_DISTANCE
    else:
        feet = sensordata[..., _SENS_FOOT].reshape(sensordata.shape[:-1] + (4, 3))
        fx, fz = feet[..., 0], feet[..., 2]
        feet_on_top = np.all(
            (fx > task.near) & (fx < task.far) & (fz > task.height + FOOT_RADIUS - 0.01), axis=-1
        )
        success = (x >= task.near + SUCCESS_DISTANCE) & feet_on_top
    success = success & ~terminated
    return {
        "reward": reward,
        "reward_forward": reward_forward,
        "reward_ctrl": reward_ctrl,
        "reward_orientation": reward_orientation,
        "x_velocity": x_velocity,
        "up_z": up_z,
        "terminated": terminated,
        "overturned": overturned,
        "trunk_low": trunk_low,
        "joint_limit": joint_limit,
        "nonfinite": nonfinite,
        "success": success,
    }


_LO, _HI = _JOINT_RANGE[:, 0].copy(), _JOINT_RANGE[:, 1].copy()


def step_terms_one(
    x_before: float,
    qpos: np.ndarray,
    qvel: np.ndarray,
    sensordata: np.ndarray,
    action: np.ndarray,
    task: Task,
    p: TermParams,
) -> dict[str, float | bool]:
    """:func:`step_terms` for one state (what ``env.step`` calls), in Python floats.

    The same operations in the same order on IEEE doubles, so every value equals the
    batched one bit for bit (tested); about 10x less Python/numpy overhead per call.
    """
    x, z = float(qpos[0]), float(qpos[2])
    qx, qy, qz = float(qpos[4]), float(qpos[5]), float(qpos[6])
    x_velocity = (x - x_before) / p.dt
    reward_forward = p.forward_reward_weight * x_velocity
    a = action.tolist()
    ss = a[0] * a[0]
    for v in a[1:]:
        ss = ss + v * v
    reward_ctrl = -p.ctrl_cost_weight * ss
    reward_orientation = -p.orientation_cost_weight * (4.0 * (qx * qx + qy * qy + qz * qz))
    reward = reward_forward + reward_ctrl + reward_orientation
    up_z = 1.0 - 2.0 * (qx * qx + qy * qy)
    overturned = up_z < p.min_up_z
    support = task.height if (task.near <= x <= task.far) else 0.0
    trunk_low = (z - support) < p.min_trunk_height
    q = qpos[7:19]
    # max(lo - q, q - hi, 0) > tol  <=>  max(lo - q, q - hi) > tol  (tol >= 0; NaN: False in both)
    joint_limit = bool((np.maximum(_LO - q, q - _HI) > p.joint_limit_tolerance).any())
    nonfinite = not (np.isfinite(qpos).all() and np.isfinite(qvel).all()) or bool((np.abs(qvel) > p.max_speed).any())
    terminated = overturned or trunk_low or joint_limit or nonfinite
    if task.kind == "hurdle":
        success = x >= task.far + SUCCESS_DISTANCE
    else:
        feet = sensordata[_SENS_FOOT].tolist()
        near, far, top = task.near, task.far, task.height + FOOT_RADIUS - 0.01
        success = x >= near + SUCCESS_DISTANCE and all(
            near < feet[3 * i] < far and feet[3 * i + 2] > top for i in range(4)
        )
    return {
        "reward": reward, "reward_forward": reward_forward, "reward_ctrl": reward_ctrl,
        "reward_orientation": reward_orientation, "x_velocity": x_velocity, "up_z": up_z,
        "terminated": terminated, "overturned": overturned, "trunk_low": trunk_low,
        "joint_limit": joint_limit, "nonfinite": nonfinite, "success": success and not terminated,
    }
