"""The SB3 callbacks :func:`bench.train.train` composes with ``CallbackList``.

* :class:`PeriodicEvaluation`: deterministic evaluation every ``eval_freq`` steps,
  rows appended to ``eval.csv`` as it goes (and its means logged as :data:`EVAL_SCALARS`
  through SB3's logger: TensorBoard with ``--tensorboard``); an optional ``callback_after_eval``
  child (as SB3's own ``EvalCallback`` has) decides whether training goes on.
* :class:`OnEvalHook`: the child that calls a plain ``on_eval(timesteps, returns)``
  function (tuning's pruning, early stops) and stops training when it returns False.
* :class:`RolloutCheckpoint`: checkpoints at rollout starts, every ``every_steps``
  steps and every ``every_seconds`` of wall clock, so resumed runs keep the
  rollout boundaries and an early kill is still resumable.

SB3's ``EvalCallback`` / ``CheckpointCallback`` are not used as they are: the
former writes ``evaluations.npz`` (we keep the tidy ``eval.csv``) and both act on
``_on_step`` only, while a checkpoint must be taken at a rollout boundary.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from bench.io import atomic_write_csv
from bench.runfolder import RunFolder

EVAL_COLUMNS = ["timesteps", "episode", "return", "length"]
SUCCESS_COLUMN = "is_success"  # added to eval.csv when the env reports info["is_success"] (latched per episode)

EVAL_SCALARS = ("eval/mean_return", "eval/mean_length", "eval/success_rate")  # TensorBoard, per evaluation

OnEval = Callable[[int, np.ndarray], "bool | None"]


class Diverged(RuntimeError):
    """Training produced NaN (in losses, actions or evaluation returns)."""


class PeriodicEvaluation(BaseCallback):
    """Evaluate when the step count crosses a multiple of ``eval_freq`` (and at step 0).

    ``rows`` holds the evaluations so far (kept on resume); each evaluation appends
    ``eval_episodes`` rows and rewrites ``run_dir/eval.csv`` atomically. Envs that report
    ``info["is_success"]`` (the Laikago tasks) get an ``is_success`` column: the flag at the
    episode's last step, so success rate against env steps comes from the deterministic policy.
    """

    def __init__(self, eval_env, run_dir: Path, eval_freq: int, eval_episodes: int, eval_seed: int,
                 rows: list[dict], callback_after_eval: BaseCallback | None = None):
        super().__init__()
        self.eval_env = eval_env
        self.run_dir = Path(run_dir)
        self.eval_freq = eval_freq
        self.eval_episodes = eval_episodes
        self.eval_seed = eval_seed
        self.rows = rows
        self.callback_after_eval = callback_after_eval
        if callback_after_eval is not None:
            callback_after_eval.parent = self
        last = max((r["timesteps"] for r in rows), default=-1)
        self.next_eval = (last // eval_freq + 1) * eval_freq if eval_freq else None
        self.last_returns: np.ndarray | None = None
        self.eval_time = 0.0

    def _init_callback(self) -> None:
        if self.callback_after_eval is not None:
            self.callback_after_eval.init_callback(self.model)

    def _on_training_start(self) -> None:
        if self.eval_freq and not self.rows:
            self.evaluate()

    def _on_step(self) -> bool:
        if self.eval_freq and self.num_timesteps >= self.next_eval:
            return self.evaluate()
        return True

    def evaluate(self) -> bool:
        """Evaluate now; return False when the after-eval callback asks to stop."""
        import pandas as pd
        from stable_baselines3.common.evaluation import evaluate_policy
        from stable_baselines3.common.vec_env import sync_envs_normalization

        t0 = time.perf_counter()
        steps = int(self.model.num_timesteps)
        if self.eval_freq:
            self.next_eval = (steps // self.eval_freq + 1) * self.eval_freq
        if self.model.get_vec_normalize_env() is not None:
            sync_envs_normalization(self.model.get_env(), self.eval_env)
        self.eval_env.seed(self.eval_seed)  # the same start states at every evaluation
        successes: list = []

        def on_step(local_vars, _globals) -> None:  # SB3 calls it per env step; count real episode ends
            info = local_vars["info"]
            if local_vars["done"] and "episode" in info:
                successes.append(bool(info[SUCCESS_COLUMN]) if SUCCESS_COLUMN in info else None)

        returns, lengths = evaluate_policy(self.model, self.eval_env, n_eval_episodes=self.eval_episodes,
                                           deterministic=True, return_episode_rewards=True, warn=False,
                                           callback=on_step)
        returns = np.asarray(returns, dtype=float)
        for i, (ret, length) in enumerate(zip(returns, lengths)):
            row = {"timesteps": steps, "episode": i, "return": float(ret), "length": int(length)}
            if i < len(successes) and successes[i] is not None:
                row[SUCCESS_COLUMN] = successes[i]
            self.rows.append(row)
        columns = EVAL_COLUMNS + ([SUCCESS_COLUMN] if any(SUCCESS_COLUMN in r for r in self.rows) else [])
        atomic_write_csv(RunFolder(self.run_dir).eval_csv, pd.DataFrame(self.rows, columns=columns))
        self._log_scalars(steps, returns, lengths, successes)
        self.eval_time += time.perf_counter() - t0
        if not np.all(np.isfinite(returns)):
            raise Diverged(f"evaluation return is not finite at step {steps}")
        self.last_returns = returns
        if self.callback_after_eval is not None:
            return self.callback_after_eval.on_step()
        return True


    def _log_scalars(self, steps: int, returns: np.ndarray, lengths, successes: list) -> None:
        """The evaluation through SB3's logger, dumped at this evaluation's step (as SB3's own
        ``EvalCallback`` dumps ``eval/mean_reward``), so ``--tensorboard`` shows :data:`EVAL_SCALARS`
        at the steps of eval.csv; ``eval/success_rate`` only where the env reports success."""
        self.logger.record("eval/mean_return", float(np.mean(returns)))
        self.logger.record("eval/mean_length", float(np.mean(lengths)))
        known = [s for s in successes if s is not None]
        if known:
            self.logger.record("eval/success_rate", float(np.mean(known)))
        self.logger.dump(steps)


class OnEvalHook(BaseCallback):
    """Child of :class:`PeriodicEvaluation`: ``on_eval(timesteps, returns) is False`` stops training."""

    def __init__(self, on_eval: OnEval):
        super().__init__()
        self.on_eval = on_eval
        self.stopped = False

    def _on_step(self) -> bool:
        if self.on_eval(int(self.model.num_timesteps), self.parent.last_returns) is False:
            self.stopped = True
            return False
        return True


class RolloutCheckpoint(BaseCallback):
    """Call ``save()`` at the first rollout start past a multiple of ``every_steps``, or
    ``every_seconds`` after the previous checkpoint (or the start of this session).

    ``every_steps`` 0 turns the step trigger off, ``every_seconds`` 0 the clock trigger.
    """

    def __init__(self, save: Callable[[], None], every_steps: int, every_seconds: float, start_steps: int,
                 clock: Callable[[], float] = time.monotonic):
        super().__init__()
        if every_steps < 0 or every_seconds < 0:
            raise ValueError("checkpoint intervals must be >= 0")
        self.save = save
        self.every_steps = every_steps
        self.every_seconds = every_seconds
        self.clock = clock
        self.next_ckpt = (start_steps // every_steps + 1) * every_steps if every_steps else None
        self.last_steps = start_steps
        self.last_time = clock()

    def _on_rollout_start(self) -> None:
        steps = self.num_timesteps
        due_steps = self.every_steps and steps >= self.next_ckpt
        due_clock = (self.every_seconds and steps > self.last_steps
                     and self.clock() - self.last_time >= self.every_seconds)
        if due_steps or due_clock:
            self.save()
            self.last_steps, self.last_time = steps, self.clock()
            if self.every_steps:
                self.next_ckpt = (steps // self.every_steps + 1) * self.every_steps

    def _on_step(self) -> bool:
        return True
