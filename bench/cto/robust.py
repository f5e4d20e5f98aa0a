"""CTO v2 (issue 28, step 2): references that succeed from perturbed starts, and the table that
measures it.

Perturbed start
---------------
The env's exact standing start (``reset_noise_scale=0``, ``reset(seed, options)``), then

* every joint angle offset by ``u_j ~ U[-joint_noise, joint_noise]`` (0.02 rad: the env's own
  training reset noise, ``reset_noise_scale=0.02``, which RL sees at every reset), and
* the trunk's forward velocity (``qvel[0]``, the whole robot moves with it) offset by
  ``dv ~ U[-speed_noise, speed_noise]`` (0.3 m/s),

followed by ``mj_forward``. The *approach* is part of the trajectory (a run-up from standing,
block near face ``0.5 + x`` m ahead of the start; ``bench cto --x 0.8``: 1.1 m ahead of the
front feet), so the approach speed of the nominal start is 0 and the speed perturbation is a
+-0.3 m/s shove at the start of the run-up. Chosen over start states that carry a running
speed (1-2.5 m/s in ``qvel`` with a standing pose): such a state is not one the robot can be in
(its feet would slide at that speed, no gait phase), whereas a run-up reference passes
through every speed from 0 to its take-off speed, so a policy arriving at its own speed can be
handed over at the phase whose speed matches (issue 28 step 3's nearest-state clock).

Robust objective
----------------
``f(x) = mean_k f_k(x)`` over a FIXED set of K perturbed starts per stage (seeded: the same
starts in every generation, so CMA-ES compares candidates on the same draws), ``f_k`` the v0
objective from start k with every termination penalised (also after success: a reference
should land). A candidate "succeeds" when its success rate over the K starts reaches
``target``; that drives the stage's early stop. How well the stored solution generalises is
measured afterwards on perturbations it never saw (:func:`success_from_starts` on a fresh
draw: ``bench cto --robustness``).

Hand-written (no library does perturbed-start open-loop evaluation of a MuJoCo env); the
physics runs in ``mujoco.rollout`` through :class:`envs.laikago.OpenLoopRollout`, and every
start is checked against ``env.step`` in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.cto.evaluator import RESET_SEED, Evaluator
from bench.cto.trajectory import knots_to_actions, objective

JOINT_NOISE = 0.02  # rad, uniform, on every joint angle (the env's training reset noise)
SPEED_NOISE = 0.3  # m/s, uniform, on the trunk's forward velocity


@dataclass(frozen=True)
class Perturbations:
    """K start perturbations: joint offsets (K, 12) rad and forward-velocity offsets (K,) m/s."""

    joints: np.ndarray
    dv: np.ndarray

    def __len__(self) -> int:
        return len(self.dv)

    @classmethod
    def draw(cls, n: int, seed, joint_noise: float = JOINT_NOISE, speed_noise: float = SPEED_NOISE):
        """n uniform draws from ``np.random.default_rng(seed)`` (seed may be a list of ints)."""
        rng = np.random.default_rng(seed)
        j = rng.uniform(-joint_noise, joint_noise, size=(n, 12))
        dv = rng.uniform(-speed_noise, speed_noise, size=n)
        return cls(j, dv)


def perturb(base, joints: np.ndarray, dv: float) -> None:
    """Apply one perturbation to a freshly reset env (``env.unwrapped``), then ``mj_forward``."""
    import mujoco

    base.data.qpos[7:19] += joints
    base.data.qvel[0] += dv
    mujoco.mj_forward(base.model, base.data)


def start_states(env, pert: Perturbations, options: dict, seed: int = RESET_SEED) -> list:
    """Physics states (state, warmstart) of the K perturbed starts, for ``OpenLoopRollout.run``."""
    base = env.unwrapped
    out = []
    for j, dv in zip(pert.joints, pert.dv):
        env.reset(seed=seed, options=options)
        perturb(base, j, dv)
        out.append(base.get_physics_state())
    env.reset(seed=seed, options=options)  # leave the env at its nominal start
    return out


def replay_perturbed(env, actions: np.ndarray, joints, dv, options: dict, seed: int = RESET_SEED) -> dict:
    """``env.step`` replay of ``actions`` from one perturbed start (reference for the tests)."""
    base = env.unwrapped
    env.reset(seed=seed, options=options)
    perturb(base, np.asarray(joints), float(dv))
    qpos, succ, term = [base.data.qpos.copy()], False, False
    for a in actions:
        _, _, term, trunc, info = env.step(a)
        qpos.append(base.data.qpos.copy())
        succ = bool(info["is_success"])
        if term or trunc:
            break
    return {"qpos": np.array(qpos), "is_success": succ, "terminated": bool(term)}


def success_from_starts(ro, task, actions: np.ndarray, starts: list) -> np.ndarray:
    """(N,) bool: does the one open-loop ``actions`` sequence succeed from each start?"""
    acts = np.asarray(actions)[None]
    return np.array([bool(ro.run(acts, tasks=[task], initial_state=s).is_success[0]) for s in starts])


@dataclass
class RobustResult:
    """What :func:`bench.cto.optimize.run_stage` reads from an evaluation, plus per-start detail."""

    is_success: np.ndarray  # (B,) success rate over the K starts >= target
    success_rate: np.ndarray  # (B,)
    per_start: np.ndarray  # (K, B) objectives


class RobustEvaluator(Evaluator):
    """Evaluate keyframe vectors by their mean objective over K perturbed starts.

    ``pert``: a fixed :class:`Perturbations` set, or a function ``generation -> Perturbations``
    (fresh starts each CMA-ES generation, the same for the whole population of a generation).
    ``select``: optional fixed starts on which :meth:`select` measures the success rate of a
    generation's best candidate (if it reaches ``target`` on its K starts and succeeds from the
    nominal start, whose trajectory is the one stored for imitation); the stage keeps the
    candidate with the highest such rate (ties: lower objective).
    """

    def __init__(self, task, height, x, par, workers, pert, target: float, version="v0",
                 select: Perturbations | None = None):
        super().__init__(task, height, x, par, workers, version)
        self.opts = {"height": float(height), "x": float(x)}
        self.pert_fn = pert if callable(pert) else (lambda _g: pert)
        self.target = float(target)
        self.set_generation(0)
        self.select_starts = None if select is None else start_states(self.env, select, self.opts)

    def set_generation(self, g: int) -> None:
        self.pert = self.pert_fn(g)
        self.starts = start_states(self.env, self.pert, self.opts)

    def __call__(self, xs: np.ndarray):
        acts = self.actions(xs)
        tasks = [self.task] * len(acts)
        fs, ss = [], []
        for st in self.starts:
            res = self.ro.run(acts, tasks=tasks, initial_state=st)
            fs.append(objective(res, penalise_any_termination=True))
            ss.append(res.is_success)
        self.evaluations += len(xs)
        f, rate = np.mean(fs, axis=0), np.mean(ss, axis=0)
        return f, RobustResult(rate >= self.target - 1e-12, rate, np.array(fs))

    def select(self, x: np.ndarray, f: float, res: RobustResult, i: int) -> tuple[float, float | None]:
        """(score, rate on the selection starts or None): lower score = better stored solution."""
        if self.select_starts is None:
            return f, None
        acts = self.actions(x)
        if not res.is_success[i] or not success_from_starts(self.ro, self.task, acts, [self.ro.initial_state])[0]:
            return f + 1e4, None  # not measured (the stored trajectory must succeed from the nominal start)
        rate = float(success_from_starts(self.ro, self.task, acts, self.select_starts).mean())
        return f - 1e3 * rate, rate


def stage_perturbations(cfg, k: int, which: str, generation: int = 0) -> Perturbations:
    """Seeded perturbation sets of stage k (numpy ``default_rng``):

    * "opt": the K starts of the objective in ``generation`` g, seed ``[seed, k, 1, g]`` (fresh each
      generation);
    * "select": ``cfg.select_trials`` fixed starts that pick the stored solution, ``[seed, k, 3]``;
    * "val": ``cfg.val_trials`` starts measured when the buffer is written, ``[seed, k, 2]``, seen by
      nothing in the optimisation.
    """
    n, key = {"opt": (cfg.perturbations, [cfg.seed, k, 1, generation]), "select": (cfg.select_trials, [cfg.seed, k, 3]),
              "val": (cfg.val_trials, [cfg.seed, k, 2])}[which]
    return Perturbations.draw(n, key, cfg.joint_noise, cfg.speed_noise)


def _stage_env(env_id: str, env_kwargs: dict):
    import gymnasium as gym

    import envs  # noqa: F401

    return gym.make(env_id, **env_kwargs)


def rate_of_stage(env, task_opts: dict, actions: np.ndarray, pert: Perturbations, workers: int = 1,
                  seed: int = RESET_SEED) -> np.ndarray:
    """(N,) bool successes of one stage's stored actions from the N perturbed starts."""
    from envs.laikago import OpenLoopRollout

    starts = start_states(env, pert, task_opts, seed=seed)
    with OpenLoopRollout(env, nthread=workers) as ro:
        return success_from_starts(ro, env.unwrapped.current_task, actions, starts)


def add_robustness(cfg, results, man: dict, A: dict) -> None:
    """Schema 2: store each stage's selection starts (those that picked the stored solution) and its
    measured robustness (on them and on ``cfg.val_trials`` fresh ones) in the buffer arrays and manifest."""
    M, K = len(results), cfg.select_trials
    A.update(perturb_joints=np.zeros((M, K, 12)), perturb_dv=np.zeros((M, K)), robust_objective=np.zeros(M),
             robust_rate=np.zeros(M), val_rate=np.zeros(M),
             plan=np.stack([knots_to_actions(r.best_params, cfg.par) for r in results]))
    env = _stage_env(man["env_id"], man["env_kwargs"])
    try:
        for k, r in enumerate(results):
            st = man["stages"][k]
            acts = A["plan"][k]
            po, pv = stage_perturbations(cfg, k, "select"), stage_perturbations(cfg, k, "val")
            so = rate_of_stage(env, st["reset_options"], acts, po, cfg.workers)
            sv = rate_of_stage(env, st["reset_options"], acts, pv, cfg.workers)
            A["perturb_joints"][k], A["perturb_dv"][k] = po.joints, po.dv
            A["robust_objective"][k], A["robust_rate"][k], A["val_rate"][k] = r.best_objective, so.mean(), sv.mean()
            st.update(robust_objective=float(r.best_objective), success_rate_opt=float(so.mean()),
                      success_rate_val=float(sv.mean()), val_successes=int(sv.sum()), val_trials=len(sv))
    finally:
        env.close()
    man["robustness"] = {
        "perturbations": cfg.perturbations, "select_trials": K, "joint_noise_rad": cfg.joint_noise, "speed_noise_m_s": cfg.speed_noise,
        "approach": f"run-up from standing, block near face at {0.5 + cfg.x:g} m (x = {cfg.x:g})",
        "start": "reset(seed, options) without noise; qpos[7:19] += perturb_joints[k, i]; qvel[0] += "
                 "perturb_dv[k, i]; mj_forward",
        "target": cfg.target, "val_trials": cfg.val_trials,
        "stored_starts": "perturb_joints / perturb_dv = the selection starts; robust_rate = success on them",
        "seeds": "stage k, numpy default_rng: objective in generation g [seed, k, 1, g] (K fresh starts each "
                 "generation), selection [seed, k, 3], validation [seed, k, 2]",
        "seed": cfg.seed}


def robustness_table(buf, trials: int, seed: int = 0, joint_noise: float = JOINT_NOISE,
                     speed_noise: float = SPEED_NOISE, workers: int = 1, stages=None):
    """Per stage: success rate of replaying the stored open-loop plan (:meth:`Buffer.plan`) from ``trials`` starts
    perturbed by U[+-joint_noise] rad (joints) and U[+-speed_noise] m/s (forward velocity), drawn
    from ``default_rng([seed, k])`` (stage k). Works for schema-1 and schema-2 buffers."""
    import pandas as pd

    env = buf.make_env()
    rows = []
    try:
        for k in range(len(buf)) if stages is None else stages:
            st = buf.manifest["stages"][k]
            pert = Perturbations.draw(trials, [seed, k], joint_noise, speed_noise)
            s = rate_of_stage(env, st["reset_options"], buf.plan(k), pert, workers, seed=buf.manifest["reset_seed"])
            rows.append({"task": buf.task, "stage": k, "height": float(buf.heights[k]), "trials": trials,
                         "successes": int(s.sum()), "success_rate": float(s.mean()),
                         "nominal_success": bool(buf.arrays["is_success"][k])})
    finally:
        env.close()
    return pd.DataFrame(rows)
