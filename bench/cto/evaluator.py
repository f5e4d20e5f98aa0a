"""Env construction and the nominal evaluator of CTO (split out of :mod:`bench.cto.optimize`, so
that :mod:`bench.cto.robust` and :mod:`bench.cto.running` subclass :class:`Evaluator` without
importing the optimiser, which imports them)."""

from __future__ import annotations

import numpy as np

from bench.cto.trajectory import Parametrisation, knots_to_actions, objective

ENV_IDS = {"hurdle": "LaikagoHurdle-v0", "jump_up": "LaikagoJumpUp-v0"}
ENV_VERSIONS = ("v0", "v1")  # envs/__init__.py: v1 = 5 ms physics (its own buffers)
TASK_HEIGHT_RANGE = (0.0, 0.4)  # the envs' per-reset height range U[0, 0.4]
RESET_SEED = 0
ENV_KWARGS = {"reset_noise_scale": 0.0}


def env_id_for(task: str, version: str = "v0") -> str:
    """The Gymnasium id of ``task`` at env ``version`` (``LaikagoHurdle-v1``)."""
    return ENV_IDS[task][: -len("v0")] + version


def make_env(task: str, version: str = "v0", **extra):
    import gymnasium as gym

    import envs  # noqa: F401  (registers the ids)

    return gym.make(env_id_for(task, version), **ENV_KWARGS, **extra)


class Evaluator:
    """Evaluate populations of keyframe vectors at one block height with OpenLoopRollout."""

    def __init__(self, task: str, height: float, x: float, par: Parametrisation, workers: int,
                 version: str = "v0"):
        from envs.laikago import OpenLoopRollout

        self.env = make_env(task, version)
        self.env.reset(seed=RESET_SEED, options={"height": float(height), "x": float(x)})
        self.task = self.env.unwrapped.current_task
        self.par = par
        self.ro = OpenLoopRollout(self.env, nthread=workers)
        self.evaluations = 0
        self.base = None  # (T, 12) actions the keyframes are added to (bench cto --start-base policy)

    def actions(self, xs: np.ndarray) -> np.ndarray:
        """The env actions of keyframe vector(s) ``xs`` (added to ``base`` and clipped, if set)."""
        a = knots_to_actions(np.asarray(xs), self.par)
        return a if self.base is None else np.clip(a + self.base, -1.0, 1.0)

    def rollout(self, xs: np.ndarray):
        acts = self.actions(xs)
        return self.ro.run(acts, tasks=[self.task] * len(acts))

    def __call__(self, xs: np.ndarray):
        res = self.rollout(xs)
        self.evaluations += len(xs)
        return objective(res), res

    def close(self):
        self.ro.close()
        self.env.close()
