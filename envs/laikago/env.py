"""The Gymnasium environments: :class:`LaikagoEnv` and its two registered tasks."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.spaces import Box

from envs.laikago.aids import Aids, Curriculum
from envs.laikago.block import apply_block, block_sensor
from envs.laikago.spec import (
    _SENS_TOUCH,
    ACTION_SCALE,
    ASSET_PATH,
    FRAME_SKIP,
    HURDLE_WIDTH,
    JUMP_UP_WIDTH,
    OBS_DIM,
    STAND_POSE,
    Task,
    TermParams,
    _check_range,
    check_task_param,
    standing_qpos,
)
from envs.laikago.terms import step_terms_one


class LaikagoEnv(MujocoEnv, utils.EzPickle):
    r"""
    ## Description
    Paper 000 (CTO-RL) Laikago tasks. A 25.4 kg Laikago quadruped (our MJCF
    from Unitree's description, laikago-facts.md section 1.4/1.5) starts
    standing at x = 0 and must get past a block that spans the lane. The
    block's near face is at world x = 0.5 + ``x`` m; its height is
    ``height`` m (0 = no block). ``task="jump_up"``: the block is 3 m long and
    the robot must get on top of it; ``task="hurdle"``: the block is 0.6 m wide
    and the robot must get over it.

    ## Action Space
    Box(-1, 1, (12,), float32): joint-target offsets around the standing pose
    (0, 0.67, -1.25) per leg, legs ordered FR, FL, RR, RL and joints
    (abduction, hip, knee). Target = stand + scale * a with scale
    (0.5, 1.2, 1.0) rad, clamped to the joint range by the actuator's
    ctrlrange. Actions outside [-1, 1] are clipped; a NaN or inf component
    raises ValueError (nothing is simulated). Each target is held for
    ``frame_skip`` physics steps (v0: 15 of 2 ms, v1: 6 of 5 ms; policy at
    33.3 Hz in both) by PD position actuators: kp 220 N m/rad, kd 2 (hip, knee) / 0.3 (abduction)
    N m s/rad, torque limits 55 / 20 N m. The joint speed limit is modelled as
    back-EMF damping tau_max / omega_max (1.92 hip/knee, 0.38 abduction
    N m s/rad), i.e. a linear torque-speed curve reaching zero net torque at
    the URDF speed limits 28.6 / 52.4 rad/s.

    ## Observation Space
    Box(-inf, inf, (55,), float64), see ``OBS_LAYOUT``:
    joint angles (12), joint velocities (12), trunk quaternion w,x,y,z (4),
    trunk height z (1), trunk linear velocity in the world frame (3), trunk
    angular velocity in the trunk frame (3), foot contact flags from touch
    sensors (4), previous (clipped) action (12), block sensor (4):
    [visible, height, width, distance from the trunk to the near face],
    all zeros when the block is more than 4 m ahead or behind the trunk.

    ## Rewards
    reward = reward_forward + reward_ctrl + reward_orientation, with
    * reward_forward = forward_reward_weight * x_velocity (trunk x
      displacement over the step / dt),
    * reward_ctrl = -ctrl_cost_weight * sum(a^2),
    * reward_orientation = -orientation_cost_weight * 4 sin^2(theta/2), theta
      the rotation angle between the trunk and its standing orientation.
    The same for both tasks, for trajectory optimisation and for RL.

    ## Starting State
    The standing pose with feet on the floor at rest, plus uniform noise of
    +-``reset_noise_scale`` rad on the joint angles (0 gives a fixed start).
    The block: ``height`` ~ U[height_range] and ``x`` ~ U[x_range] at each
    reset unless fixed by the constructor or by
    ``reset(options={"height": h, "x": x})`` (options win). Fixed values,
    options and ranges must be real numbers (not bools) inside
    ``envs.TASK_PARAM_RANGES`` (height [0, 0.4] m, x [0, 10] m), else ValueError.

    ## Episode End
    Terminated when the trunk up-vector z-component (R[2,2]) < ``min_up_z``
    (overturned or rolled; 0.3 = tilt over 72.5 deg), the trunk origin is less
    than ``min_trunk_height`` above the surface under it (floor, or block top
    when over the block), any joint is more than ``joint_limit_tolerance`` rad
    beyond its range, or the simulation blew up (non-finite state, any
    qvel component above ``max_speed`` = 100 m/s or rad/s, or a MuJoCo
    bad-acceleration reset). Truncated by TimeLimit
    (600 steps = 18 s when made through gymnasium.make).

    ``info["is_success"]`` (latched once reached): hurdle: trunk origin 2 m
    past the block's far face without having terminated; jump-up: trunk
    origin 2 m past the block's near face with all four foot centres above
    the block top (x within the block, z > height + foot radius - 1 cm).
    ``info["height"]`` and ``info["x"]`` carry the task parameters.

    ## Versions
    * v0: the MJCF's physics (dt 2 ms, geom solref 0.004 s = 2 dt), 15 substeps.
    * v1: ``timestep=0.005, frame_skip=6, contact_timeconst=0.01`` (``envs.V1_KWARGS``):
      dt 5 ms as legged_gym / MuJoCo Playground, the same 30 ms control step (so the
      600-step horizon, gamma and the PPO preset keep their meaning), contact time
      constant 2 x dt (MuJoCo's stable minimum). Deviation from v0: a coarser
      integration, softer contacts (the trunk stands ~1 mm lower, landings penetrate
      a few mm more); about 2x the env steps per second. v0's CTO buffers do not
      replay on v1 (open-loop jumps are dt-sensitive): v1 has its own.

    ## Training aids (deviations from paper 000, all off by default; envs.laikago.aids)
    ``success_end_steps`` (truncate N steps after the first success),
    ``success_bonus`` (once, at the first success), ``x_curriculum`` ([x0, dx]:
    block x ~ U[0, x_max], x_max from x0 growing by dx per successful episode),
    ``height_levels`` / ``height_start_level`` (legged_gym-style adaptive levels:
    height ~ U[0, 0.4 k / levels] at level k, up after a success, down after a
    failure). Meant for training envs only (bench's ``train_env_kwargs``); every
    evaluation is on the task above.

    ## Arguments
    task, height, x, height_range, x_range, block_width, frame_skip, timestep,
    contact_timeconst, forward_reward_weight, ctrl_cost_weight, orientation_cost_weight,
    min_up_z, min_trunk_height, joint_limit_tolerance, max_speed, reset_noise_scale,
    success_end_steps, success_bonus, x_curriculum, height_levels, height_start_level,
    render_mode, width, height_px, camera_name, default_camera_config.
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"]}

    def __init__(
        self,
        task: str = "hurdle",
        height: float | None = None,
        x: float | None = None,
        height_range: tuple[float, float] = (0.0, 0.4),
        x_range: tuple[float, float] = (0.0, 10.0),
        block_width: float | None = None,
        frame_skip: int = FRAME_SKIP,
        timestep: float | None = None,
        contact_timeconst: float | None = None,
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 0.01,
        orientation_cost_weight: float = 0.5,
        min_up_z: float = 0.3,
        min_trunk_height: float = 0.12,
        joint_limit_tolerance: float = 0.1,
        max_speed: float = 100.0,
        reset_noise_scale: float = 0.02,
        success_end_steps: int | None = None,
        success_bonus: float = 0.0,
        x_curriculum: tuple[float, float] | None = None,
        height_levels: int | None = None,
        height_start_level: int = 1,
        render_mode: str | None = None,
        width: int = 480,
        height_px: int = 360,
        camera_name: str | None = "track",
        default_camera_config: dict[str, Any] | None = None,
    ):
        if task not in ("jump_up", "hurdle"):
            raise ValueError(f"task must be 'jump_up' or 'hurdle', got {task!r}")
        utils.EzPickle.__init__(
            self, task=task, height=height, x=x, height_range=height_range, x_range=x_range,
            block_width=block_width, frame_skip=frame_skip, timestep=timestep,
            contact_timeconst=contact_timeconst, forward_reward_weight=forward_reward_weight,
            ctrl_cost_weight=ctrl_cost_weight, orientation_cost_weight=orientation_cost_weight,
            min_up_z=min_up_z, min_trunk_height=min_trunk_height,
            joint_limit_tolerance=joint_limit_tolerance, max_speed=max_speed,
            reset_noise_scale=reset_noise_scale, success_end_steps=success_end_steps,
            success_bonus=success_bonus, x_curriculum=x_curriculum, height_levels=height_levels,
            height_start_level=height_start_level, render_mode=render_mode, width=width,
            height_px=height_px, camera_name=camera_name, default_camera_config=default_camera_config,
        )
        self.task_kind = task
        self._fixed_height = None if height is None else check_task_param("height", height)
        self._fixed_x = None if x is None else check_task_param("x", x)
        self._height_range = _check_range("height", height_range)
        self._x_range = _check_range("x", x_range)
        if block_width is None:
            block_width = HURDLE_WIDTH if task == "hurdle" else JUMP_UP_WIDTH
        self._block_width = float(block_width)
        self._reset_noise_scale = reset_noise_scale
        self._forward_reward_weight = forward_reward_weight
        self._ctrl_cost_weight = ctrl_cost_weight
        self._orientation_cost_weight = orientation_cost_weight
        for name, v in (("timestep", timestep), ("contact_timeconst", contact_timeconst)):
            if v is not None and not (isinstance(v, (int, float)) and 0 < v < 1):
                raise ValueError(f"{name} must be None (the MJCF's) or seconds in (0, 1), got {v!r}")
        self.aids = Aids.from_kwargs(
            success_end_steps=success_end_steps, success_bonus=success_bonus, x_curriculum=x_curriculum,
            height_levels=height_levels, height_start_level=height_start_level,
        )
        self.curriculum = Curriculum(self.aids, self._height_range, self._x_range)

        MujocoEnv.__init__(
            self,
            str(ASSET_PATH),
            frame_skip,
            observation_space=None,
            render_mode=render_mode,
            width=width,
            height=height_px,
            camera_name=camera_name if default_camera_config is None else None,
            default_camera_config=default_camera_config,
        )
        if timestep is not None:  # v1: before anything reads self.dt
            self.model.opt.timestep = float(timestep)
        if contact_timeconst is not None:
            self.model.geom_solref[:, 0] = float(contact_timeconst)
        self.metadata = {
            "render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"],
            "render_fps": int(np.round(1.0 / self.dt)),
        }
        self.action_space = Box(-1.0, 1.0, shape=(12,), dtype=np.float32)
        self.observation_space = Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float64)
        self.params = TermParams(
            forward_reward_weight, ctrl_cost_weight, orientation_cost_weight, min_up_z,
            min_trunk_height, joint_limit_tolerance, max_speed, self.dt,
        )
        self.init_qpos = standing_qpos(self.model)
        self.init_qvel = np.zeros(self.model.nv)
        self.current_task = Task(task, 0.0, 0.0, self._block_width)
        self._prev_action = np.zeros(12)
        self._is_success = False
        self._warnings_at_reset = 0
        self._episode_steps = 0
        self._steps_since_success = 0

    # ------------------------------------------------------------------ task
    def _sample_task(self, options: dict | None) -> Task:
        options = dict(options or {})
        unknown = set(options) - {"height", "x"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; known: 'height', 'x'")
        h = check_task_param("height", options["height"]) if "height" in options else self._fixed_height
        x = check_task_param("x", options["x"]) if "x" in options else self._fixed_x
        if h is None:
            h = self.np_random.uniform(*self.curriculum.height_range())
        if x is None:
            x = self.np_random.uniform(*self.curriculum.x_range())
        return Task(self.task_kind, float(h), float(x), self._block_width)

    # ----------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super(MujocoEnv, self).reset(seed=seed)
        if self._episode_steps > 0 and self.curriculum.counts:  # the previous episode's outcome moves the curricula
            self.curriculum.end_episode(self._is_success)
        self.curriculum.counts = True
        self.current_task = self._sample_task(options)
        apply_block(self.model, self.current_task)
        mujoco.mj_resetData(self.model, self.data)
        obs = self.reset_model()
        if self.render_mode == "human":
            self.render()
        return obs, self._get_reset_info()

    def reset_model(self) -> np.ndarray:
        qpos = self.init_qpos.copy()
        s = self._reset_noise_scale
        if s > 0:
            qpos[7:] += self.np_random.uniform(-s, s, size=12)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = self.init_qvel
        self.data.ctrl[:] = STAND_POSE
        mujoco.mj_forward(self.model, self.data)
        self._prev_action = np.zeros(12)
        self._is_success = False
        self._episode_steps = self._steps_since_success = 0
        self._warnings_at_reset = int(self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
        return self._get_obs()

    def _task_info(self) -> dict[str, Any]:
        t = self.current_task
        return {"height": t.height, "x": t.x, "block_near_x": t.near, "block_width": t.width}

    def _get_reset_info(self) -> dict[str, Any]:
        return {"x_position": float(self.data.qpos[0]), "is_success": False, **self._task_info()}

    def _get_obs(self) -> np.ndarray:
        d = self.data
        contact = (d.sensordata[_SENS_TOUCH] > 0.0).astype(np.float64)
        return np.concatenate(
            (
                d.qpos[7:19],
                d.qvel[6:18],
                d.qpos[3:7],
                d.qpos[2:3],
                d.qvel[0:3],
                d.qvel[3:6],
                contact,
                self._prev_action,
                block_sensor(float(d.qpos[0]), self.current_task),
            )
        )

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (12,):
            raise ValueError(f"action must have shape (12,), got {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a)).tolist()
            raise ValueError(f"action must be finite, got NaN/inf at indices {bad}; the policy has "
                             f"diverged (or the caller sent a bad action)")
        a = np.clip(a, -1.0, 1.0)
        x_before = self.data.qpos[0]
        self.data.ctrl[:] = STAND_POSE + ACTION_SCALE * a
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        terms = step_terms_one(
            float(x_before), self.data.qpos, self.data.qvel, self.data.sensordata, a,
            self.current_task, self.params,
        )
        self._prev_action = a
        reward, reward_info = self._get_rew(terms)
        bad = int(self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number) > self._warnings_at_reset
        terminated = bool(terms["terminated"]) or bad
        first_success = bool(terms["success"]) and not self._is_success
        self._is_success = self._is_success or bool(terms["success"])
        self._episode_steps += 1
        truncated = False
        if self.aids.success_bonus:
            reward_info["reward_success"] = self.aids.success_bonus if first_success else 0.0
            reward += reward_info["reward_success"]
        if self._is_success and self.aids.success_end_steps is not None:
            truncated = self._steps_since_success >= self.aids.success_end_steps and not terminated
            self._steps_since_success += 1
        info = {
            "x_position": float(self.data.qpos[0]),
            "x_velocity": float(terms["x_velocity"]),
            "trunk_height": float(self.data.qpos[2]),
            "up_z": float(terms["up_z"]),
            "overturned": bool(terms["overturned"]),
            "trunk_low": bool(terms["trunk_low"]),
            "joint_limit": bool(terms["joint_limit"]),
            "unstable": bool(terms["nonfinite"]) or bad,
            "is_success": self._is_success,
            **reward_info,
            **self._task_info(),
        }
        obs = self._get_obs()
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def _get_rew(self, terms: dict[str, np.ndarray]) -> tuple[float, dict[str, float]]:
        reward_info = {
            "reward_forward": float(terms["reward_forward"]),
            "reward_ctrl": float(terms["reward_ctrl"]),
            "reward_orientation": float(terms["reward_orientation"]),
        }
        return float(terms["reward"]), reward_info

    # ------------------------------------------------------------ open loop
    def get_physics_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(full physics state, qacc_warmstart) of the current simulator state."""
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        return state, self.data.qacc_warmstart.copy()


class LaikagoJumpUpEnv(LaikagoEnv):
    __doc__ = LaikagoEnv.__doc__

    def __init__(self, **kwargs):
        super().__init__(task="jump_up", **kwargs)
        utils.EzPickle.__init__(self, **kwargs)  # pickle as this subclass


class LaikagoHurdleEnv(LaikagoEnv):
    __doc__ = LaikagoEnv.__doc__

    def __init__(self, **kwargs):
        super().__init__(task="hurdle", **kwargs)
        utils.EzPickle.__init__(self, **kwargs)  # pickle as this subclass
