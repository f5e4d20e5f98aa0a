"""One policy episode on a plain (non-vectorised) env: the loop of every test episode the suite
plays from a run's final model (``bench evaluate`` and a grid's cell tests through
:func:`bench.evaluate.run_episodes`, ``bench record``, CTO-RL's :mod:`bench.ctorl.speed`).

The periodic evaluation during training (:class:`bench.callbacks.PeriodicEvaluation`) is not this
loop on purpose: it is SB3's ``evaluate_policy`` on the run's vectorised eval env, whose
``VecNormalize`` statistics are synced from the training env at each evaluation and whose
Monitor counts real episode ends, as SB3's ``EvalCallback`` does; its episodes follow one seed
per evaluation, not one per episode, and ``eval.csv`` depends on that.

Hand-written (a dozen lines): SB3's ``evaluate_policy`` needs a VecEnv and per-episode seeds are
not its model (it seeds the env once), and the suite's test episodes reset each episode with its
own seed and ``options`` (task parameters) on the Gymnasium env.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

__all__ = ["Episode", "rollout"]

SUCCESS_KEY = "is_success"


@dataclass
class Episode:
    """One finished episode: its return (the sum of rewards, in float), length, and the ``info`` of
    its reset and of its last step."""

    ret: float
    length: int
    reset_info: dict[str, Any]
    info: dict[str, Any]

    @property
    def is_success(self) -> bool | None:
        """The last step's ``info["is_success"]``; None where the env does not report it."""
        return bool(self.info[SUCCESS_KEY]) if SUCCESS_KEY in self.info else None


def rollout(model, env, seed: int, options: dict[str, Any] | None = None,
            normalize: Callable[[np.ndarray], np.ndarray] | None = None, deterministic: bool = True,
            on_step: Callable[[int, dict[str, Any]], None] | None = None) -> Episode:
    """Play one episode of ``model`` (an SB3 model: ``predict``) on ``env`` reset with ``seed`` and
    ``options``, until it terminates or is truncated.

    ``normalize``: the run's observation normalisation (``VecNormalize.normalize_obs`` of its saved
    statistics), applied to each observation before ``predict``; ``deterministic``: the policy's mode
    (deterministic, or sampled); a recurrent policy's state (sb3-contrib's LSTM) starts afresh at the
    reset and is carried from step to step.  ``on_step(t, info)`` is called after step ``t`` (1, 2, ...).
    """
    obs, info = env.reset(seed=seed, options=dict(options) if options else None)
    reset_info = info
    ret, length, done = 0.0, 0, False
    state, first = None, np.ones(1, dtype=bool)  # a recurrent policy's (LSTM) state, reset here
    while not done:
        action, state = model.predict(obs if normalize is None else normalize(obs), state=state,
                                      episode_start=first, deterministic=deterministic)
        first = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += float(reward)
        length += 1
        done = terminated or truncated
        if on_step is not None:
            on_step(length, info)
    return Episode(ret, length, reset_info, info)
