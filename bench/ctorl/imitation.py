"""CTO-RL's imitation reward (paper 000) as a Gymnasium wrapper around a Laikago task.

Reward (training): ``r = w_imi * r_imi + (1 - w_imi) * r_task`` with ``r_task`` the env's
own reward (the one CTO optimised). Evaluation (``training=False``): the wrapper returns
``r_task`` as the reward, so CTO-RL's episode returns are on the same scale as the plain
``ppo`` baseline's; ``r_imi`` and its terms stay in ``info`` either way.

Imitation terms (motion_imitation's set, laikago-facts section 7, Peng et al. RSS 2020;
scales are hyperparameters ``k_*``, weights fixed and summing to 1, so ``r_imi`` is in
[0, 1] and exactly 1 on the reference):

======================  =====  ===========================================================  =====
term                    weight error                                                        scale
======================  =====  ===========================================================  =====
``r_pose``              0.5    sum over the 12 joints of (q_ref - q)^2                      5
``r_vel``               0.05   sum over the 12 joints of (dq_ref - dq)^2                    0.1
``r_ee``                0.2    sum over the 4 feet of dx^2 + dy^2 (foot minus trunk, in the
                               heading-aligned trunk frame) + 3 dz^2 (world foot height)    40
``r_root_pose``         0.15   ||p_ref - p||^2 + 0.5 theta^2; p = trunk position relative
                               to the block's near face (x - near, y, z); theta = rotation
                               angle between the trunk quaternions                         20
``r_root_vel``          0.1    ||v_ref - v||^2 + 0.1 ||w_ref - w||^2 (trunk linear velocity
                               in the world, angular velocity in the trunk frame)           2
======================  =====  ===========================================================  =====

each kernel ``exp(-scale * error)``. Positions are block-relative, so one reference serves
every block distance ``x``: the buffer was optimised with the block at ``x = 0`` (near face
0.5 m ahead of the trunk origin, 0.3 m ahead of the front feet). Foot positions are not
stored in the buffer; they are computed here by forward kinematics of the stored ``qpos``
(the same function is applied to the robot), so the buffer format is unchanged.

Reference and clock (paper 000): at every reset the env itself samples ``height ~ U[0, 0.4]``
and ``x ~ U[0, 10]`` (its ``height_range`` / ``x_range``); the reference is the buffer stage
with the smallest height >= height (:meth:`bench.cto.buffer.Buffer.for_height`). Only the
reference's states ``0 .. first_success_step + 1`` (the first state with success) are
imitated; the stored trajectories fall after that (reports/cto/README.md). While the robot's
block-relative trunk x is more than ``start_tol`` short of the reference start's (-0.5 m),
the clock waits and ``r_imi`` compares against the first reference state ``s_0``; from the
step on which it gets there the clock advances one reference step per env step (``clock =
"time"``, the default and paper 000's). Option ``clock = "space"`` (ours, off by default): the clock
follows the robot's block-relative trunk x instead of time, i.e. it stands at the first reference
state whose x (running maximum) is at or beyond the robot's, never moving back, and the reference
ends once the robot passes its last x. A policy that runs faster or slower than the reference (the
trained policies arrive at ~2.3 m/s where the references start from standing, reports/cto-rl) is
then compared with the reference pose *at the same place* relative to the block, where the time
clock compares it with a pose the reference reaches elsewhere.

After the reference's end the imitation term **drops out**: ``r = r_task`` (``info["imitating"]``
False, ``r_imi`` reported as 0). Holding the last state instead would keep rewarding the
reference's success pose at its block-relative position, i.e. pull the trunk back against
the forward reward that the task still pays after the block is cleared; the stored
trajectories beyond success are not worth imitating; and handing over to the task reward
is what paper 000 describes the policy doing anyway ("learns to move away from the IL
component"). A stage without success (not in the committed seed-0 buffers) is imitated
over its whole stored length.

Observation: the env's 55 values followed by 14 inputs the policy needs to follow a
time-indexed reference (DeepMimic's phase input plus motion_imitation's target frame):
``phase`` (0 while waiting, clock / F while imitating, 1 after the end), ``imitating``
(1 while the clock runs within the reference, else 0) and the reference's joint angles at
the next clock step (s_0's while waiting, the last state's after the end). The ``ppo``
baseline runs the plain env: these 14 inputs are absent there (55 inputs).

Options (off by default): ``rsi`` (DeepMimic's reference state initialisation: at a
training reset, with probability ``rsi_prob``, the robot starts in a random reference state
``j < F`` placed block-relatively, clock at ``j``); ``residual`` (the env receives
``clip(a_ref + a, -1, 1)``, with ``a_ref`` the reference's action at the clock, 0 = the
standing pose while waiting and after the end).

Written by hand: no library implements a DeepMimic-style tracking reward for an arbitrary
MuJoCo env and reference buffer (dm_control's reference_pose task is tied to its CMU
humanoid walkers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.spaces import Box

from envs.laikago import ACTION_SCALE, BLOCK_GAP, LEGS, STAND_POSE

TERM_WEIGHTS = {"r_pose": 0.5, "r_vel": 0.05, "r_ee": 0.2, "r_root_pose": 0.15, "r_root_vel": 0.1}
EXTRA_OBS = 14
_EE_WEIGHTS = np.tile([1.0, 1.0, 3.0], 4)  # dx^2 + dy^2 + 3 dz^2 per foot


@dataclass(frozen=True)
class ImitationParams:
    w_imi: float = 0.5
    start_tol: float = 0.05
    k_pose: float = 5.0
    k_vel: float = 0.1
    k_ee: float = 40.0
    k_root_pose: float = 20.0
    k_root_vel: float = 2.0
    rsi: bool = False
    rsi_prob: float = 0.9
    residual: bool = False
    clock: str = "time"  # one of bench.ctorl.CLOCKS


@dataclass
class Reference:
    """Stage k of a buffer, cut at its first success: states 0..F (F = last index)."""

    stage: int
    height: float
    q: np.ndarray        # (F+1, 12) joint angles
    dq: np.ndarray       # (F+1, 12) joint velocities
    pos: np.ndarray      # (F+1, 3) trunk position relative to the block's near face
    quat: np.ndarray     # (F+1, 4)
    vel: np.ndarray      # (F+1, 3) trunk linear velocity (world)
    angvel: np.ndarray   # (F+1, 3) trunk angular velocity (trunk frame)
    feet: np.ndarray     # (F+1, 4, 3) heading-frame x, y relative to the trunk; world z
    actions: np.ndarray  # (F, 12): action t leads from state t to t+1
    qpos: np.ndarray     # (F+1, 19) as stored (block at x_k)
    qvel: np.ndarray     # (F+1, 18)

    @property
    def last(self) -> int:
        return len(self.q) - 1

    @cached_property
    def _x_reached(self) -> np.ndarray:
        """Running maximum of the trunk's block-relative x (computed once, read at every env step)."""
        return np.maximum.accumulate(self.pos[:, 0])

    def index_at(self, x_rel: float) -> int:
        """Space clock: the first state whose running-maximum trunk x is >= ``x_rel`` (last + 1 past the end)."""
        return int(np.searchsorted(self._x_reached, x_rel, side="left"))


# ----------------------------------------------------------------------------- state features
def _yaw(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def feet_features(model: mujoco.MjModel, data: mujoco.MjData, site_ids: list[int], qpos: np.ndarray) -> np.ndarray:
    """(4, 3) foot positions: x, y relative to the trunk in its heading frame, world z.

    Forward kinematics of ``qpos`` on a scratch ``data`` (the env's own data is untouched).
    """
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    feet = data.site_xpos[site_ids].copy()
    yaw = float(_yaw(qpos[3:7]))
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = feet[:, 0] - qpos[0], feet[:, 1] - qpos[1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, feet[:, 2]], axis=1)


def rotation_angle(q1: np.ndarray, q2: np.ndarray) -> float:
    """Angle (rad) of the rotation between unit quaternions q1 and q2 (w, x, y, z).

    ``2 atan2(|v|, |w|)`` of ``conj(q1) q2``: exactly 0 for q1 == q2 (arccos of the dot
    product is not, by rounding)."""
    aw, ax, ay, az = float(q1[0]), -float(q1[1]), -float(q1[2]), -float(q1[3])
    bw, bx, by, bz = (float(v) for v in q2)
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + bw * ax + (ay * bz - az * by)
    y = aw * by + bw * ay + (az * bx - ax * bz)
    z = aw * bz + bw * az + (ax * by - ay * bx)
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def build_reference(buffer, k: int, model: mujoco.MjModel) -> Reference:
    tr = buffer.trajectory(k)
    fs = int(buffer.arrays["first_success_step"][k])
    last = fs + 1 if fs >= 0 else len(tr["actions"])
    qpos, qvel = tr["qpos"][: last + 1], tr["qvel"][: last + 1]
    near = BLOCK_GAP + float(buffer.arrays["x"][k])
    data = mujoco.MjData(model)
    sites = [model.site(f"{leg}_foot").id for leg in LEGS]
    feet = np.stack([feet_features(model, data, sites, s) for s in qpos])
    pos = qpos[:, 0:3].copy()
    pos[:, 0] -= near
    return Reference(stage=k, height=float(buffer.heights[k]), q=qpos[:, 7:19], dq=qvel[:, 6:18], pos=pos,
                     quat=qpos[:, 3:7], vel=qvel[:, 0:3], angvel=qvel[:, 3:6], feet=feet,
                     actions=tr["actions"][:last], qpos=qpos, qvel=qvel)


# ----------------------------------------------------------------------------------- wrapper
class CTOImitation(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """See the module docstring. ``buffer``: a :class:`bench.cto.buffer.Buffer` of the env's task."""

    def __init__(self, env: gym.Env, buffer, params: ImitationParams = ImitationParams(), training: bool = True):
        gym.utils.RecordConstructorArgs.__init__(self, buffer=buffer, params=params, training=training)
        gym.Wrapper.__init__(self, env)
        self.buffer = buffer
        self.params = params
        self.training = training
        base = env.unwrapped
        self._model = base.model
        self._scratch = mujoco.MjData(base.model)
        self._sites = [base.model.site(f"{leg}_foot").id for leg in LEGS]
        self.references = [build_reference(buffer, k, base.model) for k in range(len(buffer))]
        low = np.concatenate([env.observation_space.low, [0.0, 0.0], np.full(EXTRA_OBS - 2, -np.inf)])
        high = np.concatenate([env.observation_space.high, [1.0, 1.0], np.full(EXTRA_OBS - 2, np.inf)])
        self.observation_space = Box(low, high, dtype=env.observation_space.dtype)
        self.ref: Reference = self.references[-1]
        self.clock = -1  # -1: waiting at s_0

    # ------------------------------------------------------------------ helpers
    @property
    def started(self) -> bool:
        return self.clock >= 0

    @property
    def imitating(self) -> bool:
        return 0 <= self.clock <= self.ref.last

    def _near(self) -> float:
        return float(self.env.unwrapped.current_task.near)

    def _x_rel(self) -> float:
        return float(self.env.unwrapped.data.qpos[0]) - self._near()

    def _reached_start(self) -> bool:
        return self._x_rel() >= self.ref.pos[0, 0] - self.params.start_tol

    def _ref_index(self) -> int:
        return 0 if not self.started else min(self.clock, self.ref.last)

    def _augment(self, obs: np.ndarray) -> np.ndarray:
        ref = self.ref
        if not self.started:
            phase, nxt = 0.0, 0
        else:
            phase = min(self.clock, ref.last) / max(ref.last, 1)
            nxt = min(self.clock + 1, ref.last)
        extra = np.concatenate([[phase, float(self.imitating)], ref.q[nxt]])
        return np.concatenate([obs, extra]).astype(self.observation_space.dtype)

    def imitation_terms(self) -> dict[str, float]:
        """The kernel terms of the robot's current state against the reference at the clock."""
        p, ref, i = self.params, self.ref, self._ref_index()
        d = self.env.unwrapped.data
        qpos, qvel = d.qpos, d.qvel
        pos = qpos[0:3].copy()
        pos[0] -= self._near()
        feet = feet_features(self._model, self._scratch, self._sites, qpos)
        dq, dv = ref.q[i] - qpos[7:19], ref.dq[i] - qvel[6:18]
        e_pose, e_vel = float(dq @ dq), float(dv @ dv)
        df = (ref.feet[i] - feet).ravel()
        e_ee = float(df @ (df * _EE_WEIGHTS))
        dp, dl, dw = ref.pos[i] - pos, ref.vel[i] - qvel[0:3], ref.angvel[i] - qvel[3:6]
        e_root = float(dp @ dp) + 0.5 * rotation_angle(ref.quat[i], qpos[3:7]) ** 2
        e_rvel = float(dl @ dl) + 0.1 * float(dw @ dw)
        return {"r_pose": math.exp(-p.k_pose * e_pose), "r_vel": math.exp(-p.k_vel * e_vel),
                "r_ee": math.exp(-p.k_ee * e_ee), "r_root_pose": math.exp(-p.k_root_pose * e_root),
                "r_root_vel": math.exp(-p.k_root_vel * e_rvel)}

    def _ref_info(self) -> dict[str, Any]:
        return {"ref_stage": self.ref.stage, "ref_height": self.ref.height, "ref_clock": int(self.clock),
                "ref_length": self.ref.last, "imitating": self.imitating}

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        base = self.env.unwrapped
        self.ref = self.references[self.buffer.for_height(float(base.current_task.height))]
        self.clock = -1
        p = self.params
        if self.training and p.rsi and base.np_random.uniform() < p.rsi_prob:
            obs = self._reference_state_init(int(base.np_random.integers(0, self.ref.last)))
        elif self._reached_start():
            self.clock = 0
        return self._augment(obs), {**info, **self._ref_info()}

    def _reference_state_init(self, j: int) -> np.ndarray:
        """Put the robot in reference state j (block-relative), clock at j; returns the env obs."""
        base, ref = self.env.unwrapped, self.ref
        qpos = ref.qpos[j].copy()
        qpos[0] = ref.pos[j, 0] + self._near()
        base.data.qpos[:] = qpos
        base.data.qvel[:] = ref.qvel[j]
        prev = ref.actions[j - 1] if j > 0 else np.zeros(12)
        base.data.ctrl[:] = STAND_POSE + ACTION_SCALE * prev
        mujoco.mj_forward(base.model, base.data)
        base._prev_action = np.asarray(prev, dtype=np.float64).copy()
        self.clock = j
        return base._get_obs()

    def reference_action(self) -> np.ndarray:
        """The reference's action at the clock (0 = standing pose while waiting and after the end)."""
        if 0 <= self.clock < len(self.ref.actions):
            return self.ref.actions[self.clock]
        return np.zeros(12)

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if self.params.residual:
            a = np.clip(self.reference_action() + a, -1.0, 1.0)
        obs, r_task, terminated, truncated, info = self.env.step(a)
        if self.started:
            if self.params.clock == "space":
                self.clock = max(self.clock, min(self.ref.index_at(self._x_rel()), self.ref.last + 1))
            else:
                self.clock += 1
        elif self._reached_start():
            self.clock = 0
        w = self.params.w_imi
        if self.imitating or not self.started:
            terms = self.imitation_terms()
            r_imi = sum(TERM_WEIGHTS[k] * v for k, v in terms.items())
            reward = w * r_imi + (1.0 - w) * float(r_task)
        else:  # after the reference's end: imitation drops out
            terms = {k: 0.0 for k in TERM_WEIGHTS}
            r_imi = 0.0
            reward = float(r_task)
        if not self.training:
            reward = float(r_task)
        info = {**info, "r_task": float(r_task), "r_imi": float(r_imi), **terms, **self._ref_info()}
        return self._augment(obs), float(reward), terminated, truncated, info
