"""CTO-RL imitation wrapper v2 (``imitation: v2``): DeepMimic / motion_imitation practice.

Issue 28 measured why the v1 wrapper (:mod:`bench.ctorl.imitation`, the paper 000 campaign's) is
inert: it pays a standing bonus while the robot waits for the reference clock, compares a running
robot with a reference that starts at rest, and its motion_imitation kernel scales make a one-step
phase error cost 75-90 % of the pose term. v2 changes, each a documented deviation from v1:

* **Phases.** *approach* (clock -1): no imitation term; *imitating* (clock 0..F, F = the state of the
  reference's first success); *after* (clock > F): no imitation term. The weights are the same in
  every phase: ``r = w_imi r_imi + (1 - w_imi) r_task'`` with ``r_imi = 0`` outside imitation and
  ``r_task' = clip(r_task, -task_bound, task_bound)`` while imitating (the raw ``r_task`` otherwise),
  so running faster than the reference does not outbid tracking it.
* **Hand-over.** When the trunk's block-relative x first gets within ``start_tol`` of the reference
  start's, the clock starts at the *nearest* phase ``j`` in the window ``0 .. handover`` (reference
  steps), nearest by the block-relative state distance ``d_j = sum_t k_t e_t(s, ref_j)`` (the terms
  below; ``-log`` of the product of the kernels), then advances one reference step per env step.
* **Early termination** (training only; DeepMimic/motion_imitation): while imitating, the episode is
  terminated when the trunk's block-relative position is more than ``et_dist`` m from the
  reference's or its orientation more than ``et_rot`` rad off (motion_imitation's root position /
  rotation test, ``info["tracking_failed"]``).
* **RSI** (training only, DeepMimic): with probability ``rsi_prob`` (default 0.5) a reset puts the
  robot in reference state ``j ~ U{0..F-1}`` (block-relative, with its velocities), clock at ``j``.
* **Kernel scales from the reference itself.** Per stage and term, ``k_t = -ln(kernel_at_step) /
  mean_j e_t(ref_j, ref_j+1)``: a one-step phase error costs a fixed fraction of each term
  (``kernel_at_step`` = 0.5 by default), where motion_imitation's fixed scales assume smooth 30 Hz
  mocap (the CTO references' consecutive frames differ by 0.27-0.47 rad^2).
* **Feet relative to the actual block.** The foot term's heights are the foot centre's height above
  the surface under it (the block top when the foot is over the block, else the floor), for the
  reference with its stage's block and for the robot with the episode's block, so a reference for a
  0.4 m stage is not pulled to 0.4 m feet on a 0.37 m block.
* **Observation**: the env's 55 values, ``phase`` (0 before, clock/F, 1 after), ``imitating``, and
  for each offset ``o`` in ``future`` (default 1, 5, 10) the reference frame at ``clock + o``
  (clamped to 0..F; ``o - 1`` during the approach): joint angles (12), block-relative trunk position
  (3) and quaternion (4).
* **Approach** (``approach``): ``run`` (default, as above: the hand-over fires as the trunk crosses the
  reference start's x, whatever its speed) or ``stop`` (:mod:`bench.ctorl.approach`: a bounded approach
  reward toward the reference's start state, the hand-over only at the start spot at rest, training
  episodes that run past the spot terminated; ``stop_tol``, ``stop_speed``, ``stop_scale``,
  ``stop_near``; ``approach_task`` false: no task reward while approaching, only ``w_imi r_app``, so
  running fast toward or past the spot earns nothing).
* **Options**: ``residual`` (the env gets ``clip(a_ref + a)``; with ``residual_scale`` s,
  ``clip(a_ref + s a)`` while the reference runs: PPO's initial exploration noise, std 0.37 at
  ``log_std_init`` -1, takes the pass3 references from 73/80 to 0/80 successes from the spot
  (results/cto-rl-v2/noise-gate), so a residual policy must explore at the references' tolerance),
  ``curriculum_approach_only`` (training episodes started inside the reference, by RSI or a hand-over
  at reset, do not move the env's curricula: in the residual-scale pilot's task variant they pushed the
  distance curriculum to 10 m before any approach was learned), ``reset_height`` / ``reset_x`` (fix the
  task at *training* resets, for single-stage pilots; evaluation keeps the env's task), ``stages``
  (the stage heights used as references, e.g. ``(0.3, 0.4)``; a block takes the lowest listed stage at
  or above its height: fewer, more general references),
  ``episode_after`` (training episodes are truncated that many steps after the reference's end, so
  samples go to the jump rather than to running on after success; evaluation keeps the env's end).

Terms (weights as motion_imitation's, sum 1): pose ``sum dq^2``; velocity ``sum ddq^2``; feet ``sum
dx^2 + dy^2 + 3 dz^2`` (heading frame x, y relative to the trunk; z above the surface); root pose
``|dp|^2 + 0.5 theta^2`` (block-relative trunk position); root velocity ``|dv|^2 + 0.1 |dw|^2``.
Evaluation (``training=False``): the reward is ``r_task``, no RSI, no early termination; ``r_imi``
and the terms stay in ``info``. Written by hand (no library does DeepMimic tracking for an
arbitrary MuJoCo env and buffer); the reference is read through the buffer's public accessors
(``trajectory``, ``heights``, ``for_height``, ``arrays["x"]``, ``arrays["first_success_step"]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.spaces import Box

from bench.ctorl.approach import StopParams, approach_reward, at_spot, passed_spot
from bench.ctorl.imitation import TERM_WEIGHTS, CTOImitation, Reference, _yaw
from envs.laikago import BLOCK_GAP, LEGS

TERMS = tuple(TERM_WEIGHTS)
_FRAME = 19  # joint angles 12 + trunk position 3 + quaternion 4 per future frame


@dataclass(frozen=True)
class ImitationV2Params:
    w_imi: float = 0.5
    start_tol: float = 0.05
    handover: int = 10
    et_dist: float = 0.3
    et_rot: float = 0.8
    rsi: bool = True
    rsi_prob: float = 0.5
    kernel_at_step: float = 0.5
    task_bound: float = 1.0
    future: tuple[int, ...] = (1, 5, 10)
    residual: bool = False
    reset_height: float | None = None
    reset_x: float | None = None
    episode_after: int | None = None
    stages: tuple[float, ...] | None = None
    residual_scale: float = 1.0
    approach: str = "run"  # one of bench.ctorl.approach.APPROACHES
    stop_tol: float = 0.1
    stop_speed: float = 0.3
    stop_scale: float = 1.0
    stop_near: float = 0.5
    approach_task: bool = True
    stop_shape: str = "gate"
    curriculum_approach_only: bool = False


@dataclass
class Features:
    """Block-relative state features of one or many (leading axis) states."""

    q: np.ndarray       # (..., 12)
    dq: np.ndarray      # (..., 12)
    pos: np.ndarray     # (..., 3) trunk position relative to the block's near face
    quat: np.ndarray    # (..., 4)
    vel: np.ndarray     # (..., 3)
    angvel: np.ndarray  # (..., 3)
    feet: np.ndarray    # (..., 4, 3) heading-frame x, y relative to the trunk; height above the surface

    def at(self, i) -> Features:
        return Features(*(getattr(self, f)[i] for f in self.__dataclass_fields__))


def _quat_angle(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (w, x, y, z), broadcasting; exactly 0 for q1 == q2."""
    w1, v1, w2, v2 = q1[..., :1], q1[..., 1:], q2[..., :1], q2[..., 1:]
    v = w1 * v2 - w2 * v1 - np.cross(v1, v2)
    w = np.abs(np.sum(q1 * q2, axis=-1))
    return 2.0 * np.arctan2(np.sqrt(np.sum(v * v, axis=-1)), w)


def term_errors(a: Features, b: Features) -> dict[str, np.ndarray]:
    """The five error sums of state(s) ``a`` against state(s) ``b`` (broadcasting over frames)."""
    sq = lambda d: np.sum(d * d, axis=-1)  # noqa: E731
    df = a.feet - b.feet
    ee = np.sum(df[..., 0] ** 2 + df[..., 1] ** 2 + 3.0 * df[..., 2] ** 2, axis=-1)
    return {"r_pose": sq(a.q - b.q), "r_vel": sq(a.dq - b.dq), "r_ee": ee,
            "r_root_pose": sq(a.pos - b.pos) + 0.5 * _quat_angle(a.quat, b.quat) ** 2,
            "r_root_vel": sq(a.vel - b.vel) + 0.1 * sq(a.angvel - b.angvel)}


def calibrate_scales(f: Features, kernel_at_step: float) -> dict[str, float]:
    """Kernel scale per term so that the mean consecutive-frame error gives ``kernel_at_step``."""
    e = term_errors(f.at(slice(1, None)), f.at(slice(None, -1)))
    return {t: -math.log(kernel_at_step) / max(float(np.mean(e[t])), 1e-9) for t in TERMS}


class _FeetFK:
    """Foot features by forward kinematics on a scratch ``MjData`` (the env's data is untouched)."""

    def __init__(self, model: mujoco.MjModel):
        self.model, self.data = model, mujoco.MjData(model)
        self.sites = [model.site(f"{leg}_foot").id for leg in LEGS]

    def __call__(self, qpos: np.ndarray, near: float, height: float, width: float) -> np.ndarray:
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        feet = self.data.site_xpos[self.sites]
        yaw = float(_yaw(qpos[3:7]))
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = feet[:, 0] - qpos[0], feet[:, 1] - qpos[1]
        over = (feet[:, 0] >= near) & (feet[:, 0] <= near + width)
        return np.stack([c * dx + s * dy, -s * dx + c * dy, feet[:, 2] - np.where(over, height, 0.0)], axis=1)


def features_of(qpos: np.ndarray, qvel: np.ndarray, near: float, feet: np.ndarray) -> Features:
    pos = qpos[..., 0:3].copy()
    pos[..., 0] -= near
    return Features(q=qpos[..., 7:19], dq=qvel[..., 6:18], pos=pos, quat=qpos[..., 3:7], vel=qvel[..., 0:3],
                    angvel=qvel[..., 3:6], feet=feet)


class ImitationV2(CTOImitation):
    """See the module docstring. ``buffer``: a :class:`bench.cto.buffer.Buffer` of the env's task."""

    def __init__(self, env: gym.Env, buffer, params: ImitationV2Params = ImitationV2Params(), training: bool = True):
        super().__init__(env, buffer, params, training=training)
        gym.utils.RecordConstructorArgs.__init__(self, buffer=buffer, params=params, training=training)
        base = env.unwrapped
        self._fk = _FeetFK(base.model)
        width = float(base.current_task.width)
        self.ref_features, self.scales = [], []
        for k, ref in enumerate(self.references):
            near_k = BLOCK_GAP + float(buffer.arrays["x"][k])
            feet = np.stack([self._fk(s, near_k, ref.height, width) for s in ref.qpos])
            f = features_of(ref.qpos, ref.qvel, near_k, feet)
            self.ref_features.append(f)
            self.scales.append(calibrate_scales(f, params.kernel_at_step))
        n = 2 + _FRAME * len(params.future)
        low = np.concatenate([env.observation_space.low, [0.0, 0.0], np.full(n - 2, -np.inf)])
        high = np.concatenate([env.observation_space.high, [1.0, 1.0], np.full(n - 2, np.inf)])
        self.observation_space = Box(low, high, dtype=env.observation_space.dtype)
        self._k = len(self.references) - 1
        self._stop = StopParams(params.stop_tol, params.stop_speed, params.stop_scale, params.stop_near,
                                params.stop_shape)
        from bench.ctorl import stage_indices

        self._stages = stage_indices({"stages": params.stages}, buffer)  # once, not at every reset

    # ------------------------------------------------------------------ state
    def stage_for(self, h: float) -> int:
        """The reference stage for a block of height ``h``: the buffer's rule (the lowest stage at or
        above ``h``, else the highest) over the stages ``params.stages`` lists (all when None)."""
        return self.buffer.for_height(h, self._stages)

    def robot_features(self) -> Features:
        d, t = self.env.unwrapped.data, self.env.unwrapped.current_task
        feet = self._fk(d.qpos, float(t.near), float(t.height), float(t.width))
        return features_of(d.qpos.copy(), d.qvel.copy(), float(t.near), feet)

    def distances(self, js) -> np.ndarray:
        """Block-relative state distance ``sum_t k_t e_t`` of the robot to reference states ``js``."""
        e = term_errors(self.robot_features(), self.ref_features[self._k].at(js))
        return sum(self.scales[self._k][t] * e[t] for t in TERMS)

    def handover_phase(self) -> int:
        js = np.arange(0, min(self.params.handover, self.ref.last) + 1)
        return int(js[np.argmin(self.distances(js))])

    def imitation_terms(self) -> dict[str, float]:
        """The kernels of the robot's state against the reference at the clock (1 on the reference)."""
        i = min(max(self.clock, 0), self.ref.last)
        e = term_errors(self.robot_features(), self.ref_features[self._k].at(i))
        return {t: math.exp(-self.scales[self._k][t] * float(e[t])) for t in TERMS}

    def tracking_failed(self) -> bool:
        """Early termination test: trunk position / orientation too far from the reference's."""
        i = min(max(self.clock, 0), self.ref.last)
        r, d = self.ref_features[self._k].at(i), self.env.unwrapped.data
        dp = d.qpos[0:3] - (r.pos + np.array([self._near(), 0.0, 0.0]))
        return bool(np.linalg.norm(dp) > self.params.et_dist
                    or float(_quat_angle(r.quat, d.qpos[3:7])) > self.params.et_rot)

    # ------------------------------------------------------------------ approach: stop
    def spot_error(self) -> tuple[float, float]:
        """Signed trunk x past the reference's start spot (m) and planar speed error against frame 0's (m/s)."""
        f, v = self.ref_features[self._k], self.env.unwrapped.data.qvel
        d = self._x_rel() - float(f.pos[0, 0])
        return d, math.hypot(float(v[0] - f.vel[0, 0]), float(v[1] - f.vel[0, 1]))

    def approach_reward(self) -> float:
        """The bounded approach reward (:func:`bench.ctorl.approach.approach_reward`) of the current state."""
        f, q = self.ref_features[self._k], self.env.unwrapped.data.qpos[7:19]
        pose = math.exp(-self.scales[self._k]["r_pose"] * float(np.sum((q - f.q[0]) ** 2)))
        return approach_reward(*self.spot_error(), pose, self._stop)

    def _hand_over(self) -> None:
        """Start the clock if the robot is ready: at the start x (``run``), at the spot at rest (``stop``)."""
        if self.params.approach == "run":
            if self._reached_start():
                self.clock = self.handover_phase()
        elif at_spot(*self.spot_error(), self._stop):
            self.clock = self.handover_phase()
            if self.tracking_failed():  # trunk outside the ET bounds of the hand-over frame: not yet
                self.clock = -1

    def _augment(self, obs: np.ndarray) -> np.ndarray:
        ref, f = self.ref, self.ref_features[self._k]
        phase = 0.0 if not self.started else min(self.clock, ref.last) / max(ref.last, 1)
        frames = []
        for o in self.params.future:
            j = int(np.clip(self.clock + o, 0, ref.last))
            frames += [f.q[j], f.pos[j], f.quat[j]]
        return np.concatenate([obs, [phase, float(self.imitating)], *frames]).astype(self.observation_space.dtype)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        p = self.params
        fixed = {k: v for k, v in (("height", p.reset_height), ("x", p.reset_x)) if v is not None}
        if self.training and fixed:
            options = {**fixed, **(options or {})}
        obs, info = self.env.reset(seed=seed, options=options)
        base = self.env.unwrapped
        self._k = self.stage_for(float(base.current_task.height))
        self.ref: Reference = self.references[self._k]
        self.clock = -1
        if self.training and p.rsi and base.np_random.uniform() < p.rsi_prob:
            obs = self._reference_state_init(int(base.np_random.integers(0, self.ref.last)))
        else:
            self._hand_over()
        if self.training and p.curriculum_approach_only and self.started:
            base.curriculum.counts = False  # started inside the reference: says nothing about the approach
        return self._augment(obs), {**info, **self._ref_info()}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if self.params.residual:
            scale = self.params.residual_scale if 0 <= self.clock < len(self.ref.actions) else 1.0
            a = np.clip(self.reference_action() + scale * a, -1.0, 1.0)
        obs, r_task, terminated, truncated, info = self.env.step(a)
        if self.started:
            self.clock += 1
        else:
            self._hand_over()
        failed, extra = False, {}
        if self.imitating:
            terms = self.imitation_terms()
            r_imi = sum(TERM_WEIGHTS[t] * v for t, v in terms.items())
            task = float(np.clip(r_task, -self.params.task_bound, self.params.task_bound))
            failed = self.training and self.tracking_failed()
        else:
            terms, r_imi, task = {t: 0.0 for t in TERMS}, 0.0, float(r_task)
        w = self.params.w_imi
        reward = w * r_imi + (1.0 - w) * task if self.training else float(r_task)
        if self.params.approach == "stop" and not self.started:
            r_app, passed = self.approach_reward(), passed_spot(self.spot_error()[0], self._stop)
            failed = self.training and passed
            if self.training:
                reward = w * r_app + (1.0 - w) * task if self.params.approach_task else w * r_app
            extra = {"r_approach": r_app, "passed_start": passed}
        info = {**info, "r_task": float(r_task), "r_imi": float(r_imi), **terms, **self._ref_info(),
                "tracking_failed": failed, **extra}
        n = self.params.episode_after
        cut = self.training and n is not None and self.started and self.clock - self.ref.last >= n
        return self._augment(obs), float(reward), bool(terminated or failed), bool(truncated or cut), info


def params_v2(hp: dict[str, Any]) -> ImitationV2Params:
    """ImitationV2Params from resolved hyperparameters (``null`` rsi / rsi_prob: v2's defaults)."""
    d = ImitationV2Params()
    vals = {k: hp.get(k, getattr(d, k)) for k in ImitationV2Params.__dataclass_fields__}
    vals = {k: getattr(d, k) if v is None and k in ("rsi", "rsi_prob") else v for k, v in vals.items()}
    vals["future"] = tuple(int(o) for o in vals["future"])
    vals["stages"] = None if vals["stages"] is None else tuple(float(h) for h in vals["stages"])
    return ImitationV2Params(**vals)
