"""Trajectory parametrisation and objective of CTO (curricular trajectory optimisation).

Parametrisation (what CMA-ES searches)
--------------------------------------
An open-loop sequence of joint targets, given as **keyframes** (knots) of
offsets around the standing pose, in the env's action units:
``target = STAND_POSE + ACTION_SCALE * a`` with ``a in [-1, 1]^12`` (0.5 rad
abduction, 1.2 rad hip, 1.0 rad knee per unit), so ``a = 0`` *is* the standing
pose and the all-zero parameter vector is "stand still".

* **Channels.** 4, sagittally symmetric: front hip, front knee, rear hip, rear
  knee; the left leg copies the right leg and the abductions stay at 0. Both
  tasks are straight-ahead jumps over a block that spans the whole lane, so a
  lateral degree of freedom only adds roll (which the orientation cost and the
  overturn test punish) and triples the search dimension. The throwaway search
  in ``envs/tools/feasibility_cma.py`` solved 0.1-0.4 m for both tasks with this
  choice; it is our best evidence of what works.
* **Keyframe spacing.** One knot every ``knot_steps = 5`` control steps
  (0.15 s). A stance or flight phase of a jump lasts 0.1-0.3 s, so 0.15 s
  resolves a push-off, a tuck and a landing while keeping the dimension small:
  a 3.6 s horizon (120 control steps, long enough for the 3.1 m / 2.5 m that
  success needs: first successes in the feasibility search at 1.3-3.5 s) has
  K = 25 knots, i.e. 100 parameters.
* **Interpolation.** Piecewise linear between knots, evaluated at each 0.03 s
  control step, then clipped to [-1, 1] (as ``env.step`` clips). Linear keeps
  every target inside the convex hull of its two knots (no spline overshoot
  beyond the joint range) and the PD actuators (kp 220, force and speed
  limited) smooth the remaining corners.
* **Gait (CTO v2, ``gait="phase"``).** One extra parameter, the last of the vector: the left
  legs play the right legs' keyframe curves *delayed* by ``phase * knot_steps`` control steps
  (linear interpolation between steps, clamped to the first / last knot at the ends). 0 is the
  symmetric bound above; 1 delays the left legs by one knot (0.15 s); a trot or gallop needs a
  nonzero offset. Issue 28: the trained policies run an asymmetric gait and the v0 references
  cannot; an offset costs one dimension, separate left/right knots would double the dimension
  (200), too many for CMA-ES on 2 cores.
* **Block.** Fixed during optimisation at ``x = 0`` (near face at world
  x = 0.5 m, 0.3 m ahead of the front feet, 0.22 m ahead of the nose); only the
  height changes along the curriculum.
* **Start.** ``reset(seed=0, options={"height": h, "x": x})`` with
  ``reset_noise_scale=0``: the exact standing pose, so a stored action
  sequence replays bit for bit through ``env.step``.

Objective (CMA-ES minimises ``f``)
----------------------------------
``f = -(R + 100 * success - 30 * terminated_before_success)`` where ``R`` is the
episode return of the env's task reward (``w_f * x_velocity - w_c * |a|^2 -
w_o * 4 sin^2(theta/2)`` per step, summed over the steps before termination,
exactly as RL sees it, from :func:`envs.laikago.step_terms`).

* The **success bonus** (100) makes a success beat the failures CMA-ES meets:
  the forward term sums x-velocity per step, i.e. about 33 per metre travelled
  (1 / 0.03 s), so the 3.1 m (hurdle) / 2.5 m (jump-up) that success needs is
  worth ~80-100; a fast dive against the block or a run that stops just short
  scores nearly as much, and the bonus separates the two by a margin of the
  same size as the whole return.
* **CTO v2** (``penalise_any_termination=True``): the penalty applies to every
  termination, also after success, so a reference lands and stays up (v0 references often fall
  after clearing the block, which a policy would then be asked to imitate).
* The **termination penalty** (30, only when termination comes before
  success) removes the incentive to end an episode early to stop paying the
  orientation and control costs, and ranks "fell" below "stood still".
  Termination after success is not penalised (success is latched, as in the
  env).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

CHANNELS = 4  # front hip, front knee, rear hip, rear knee
SUCCESS_BONUS = 100.0
TERMINATION_PENALTY = 30.0


GAITS = ("symmetric", "phase")


@dataclass(frozen=True)
class Parametrisation:
    horizon_steps: int = 120  # 3.6 s at 0.03 s per control step
    knot_steps: int = 5  # control steps between keyframes (0.15 s)
    gait: str = "symmetric"  # or "phase": + 1 parameter, the left legs' delay in knots

    @property
    def n_knots(self) -> int:
        return int(np.ceil(self.horizon_steps / self.knot_steps)) + 1

    @property
    def dim(self) -> int:
        return self.n_knots * CHANNELS + (self.gait == "phase")

    def to_dict(self) -> dict:
        d = {**asdict(self), "n_knots": self.n_knots, "dim": self.dim, "channels": CHANNELS,
             "interpolation": "linear", "symmetry": "left = right, abduction 0"}
        if self.gait == "symmetric":
            d.pop("gait")  # as v0 manifests wrote it
        else:
            d["symmetry"] = ("left legs = right legs delayed by params[-1] * knot_steps control steps, "
                             "abduction 0")
        return d


def _interp(kn: np.ndarray, t: np.ndarray) -> np.ndarray:
    """kn (..., K, C) knots, t (..., T) positions in knot units -> (..., T, C), linear, clamped."""
    K = kn.shape[-2]
    t = np.clip(t, 0.0, K - 1)
    i0 = np.clip(np.floor(t).astype(int), 0, K - 1)
    i1 = np.clip(i0 + 1, 0, K - 1)
    w = (t - np.floor(t))[..., None]
    take = lambda i: np.take_along_axis(kn, i[..., None], axis=-2)  # noqa: E731
    return take(i0) * (1 - w) + take(i1) * w


def knots_to_actions(params: np.ndarray, par: Parametrisation) -> np.ndarray:
    """(..., dim) keyframe parameters -> (..., horizon_steps, 12) actions in [-1, 1]."""
    p = np.asarray(params, dtype=np.float64)
    if p.shape[-1] != par.dim:
        raise ValueError(f"expected {par.dim} parameters, got {p.shape[-1]}")
    K = par.n_knots
    batch = p.shape[:-1]
    kn = p[..., : K * CHANNELS].reshape(batch + (K, CHANNELS))
    t = np.arange(par.horizon_steps) / par.knot_steps
    if par.gait == "symmetric":
        i0 = np.clip(np.floor(t).astype(int), 0, K - 1)
        i1 = np.clip(i0 + 1, 0, K - 1)
        w = (t - np.floor(t))[:, None]
        right = left = kn[..., i0, :] * (1 - w) + kn[..., i1, :] * w  # (..., T, 4)
    else:
        tt = np.broadcast_to(t, batch + t.shape)
        right = _interp(kn, tt)
        left = _interp(kn, tt - p[..., -1:])
    a = np.zeros(batch + (par.horizon_steps, 12))
    for leg in range(4):  # FR, FL, RR, RL
        front = leg < 2
        ch = right if leg % 2 == 0 else left
        a[..., 3 * leg + 1] = ch[..., 0 if front else 2]
        a[..., 3 * leg + 2] = ch[..., 1 if front else 3]
    return np.clip(a, -1.0, 1.0)


def objective(res, penalise_any_termination: bool = False) -> np.ndarray:
    """CMA-ES objective (minimised) of a :class:`envs.laikago.RolloutResult`."""
    term = res.terminated.any(1)
    if not penalise_any_termination:
        term = term & ~res.is_success
    return -(res.returns + SUCCESS_BONUS * res.is_success - TERMINATION_PENALTY * term)
