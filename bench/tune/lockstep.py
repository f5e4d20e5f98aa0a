"""K seeds of one trial in lockstep (:class:`Lockstep`): each evaluation waits for every seed, the
aggregate (:func:`aggregate`) is reported to Optuna once and one prune verdict goes to all (see
:mod:`bench.tune.objective`)."""

from __future__ import annotations

import threading
from typing import Callable

import numpy as np


def aggregate(per_seed: list[np.ndarray], how: str) -> float:
    """Mean over seeds of each seed's mean return, or IQM of all episodes pooled."""
    if how == "iqm":
        from scipy.stats import trim_mean

        return float(trim_mean(np.concatenate(per_seed), 0.25))
    return float(np.mean([np.mean(r) for r in per_seed]))


class Lockstep:
    """Synchronise K seeds' evaluations; report the aggregate to ``report(step, value) -> prune?``.

    An evaluation at or past ``budget`` steps ends every seed (the trial is
    complete there, not pruned).  :meth:`arrive` records an evaluation without
    waiting (the process runner); :meth:`hook` is the waiting form for seeds
    in threads (test stand-ins of ``train``).
    """

    def __init__(self, k: int, how: str, window: int, report: Callable[[int, float], bool],
                 budget: int | None = None):
        self.k, self.how, self.window, self.report, self.budget = k, how, window, report, budget
        self.cond = threading.Condition()
        self.pending: dict[int, dict[int, tuple[int, np.ndarray]]] = {}  # eval index -> seed -> (step, returns)
        self.decided: dict[int, bool] = {}                    # eval index -> continue?
        self.history: list[tuple[int, float]] = []            # (step, aggregate)
        self.values: list[tuple[int, float]] = []             # (step, intermediate value)
        self.counts = [0] * k
        self.finished: set[int] = set()
        self.abort = False
        self.pruned_at: int | None = None

    def arrive(self, i: int, step: int, returns: np.ndarray) -> int:
        """Seed i reached an evaluation; returns its index (decided once every seed is there)."""
        with self.cond:
            n = self.counts[i]
            self.counts[i] += 1
            self.pending.setdefault(n, {})[i] = (int(step), np.asarray(returns, dtype=float))
            self._maybe_decide(n)
            return n

    def decision(self, n: int) -> bool:
        """Whether seeds at evaluation ``n`` continue (False also while undecided or aborted)."""
        return self.decided.get(n, False) and not self.abort

    def hook(self, i: int) -> Callable[[int, np.ndarray], bool]:
        def on_eval(step: int, returns: np.ndarray) -> bool:
            n = self.arrive(i, step, returns)
            with self.cond:
                while n not in self.decided and not self.abort:
                    self.cond.wait(timeout=1.0)
            return self.decision(n)

        return on_eval

    def _maybe_decide(self, n: int) -> None:
        """Decide evaluation n once every seed still training has reported it."""
        got = self.pending.get(n, {})
        waiting_for = set(range(self.k)) - set(got) - self.finished
        if n in self.decided or waiting_for or not got:
            return
        step = max(s for s, _ in got.values())
        agg = aggregate([r for _, r in got.values()], self.how)
        self.history.append((step, agg))
        if step == 0:
            # the untrained policy: the same in every trial with the same seeds and network, so it
            # says nothing about the hyperparameters, and as a trial's "best so far" it would shield
            # non-learning trials from the median pruner
            self.decided[n] = True
            self.cond.notify_all()
            return
        recent = [v for s, v in self.history if s > 0][-self.window:]
        value = float(np.mean(recent))
        self.values.append((step, value))
        at_budget = self.budget is not None and step >= self.budget
        prune = bool(self.report(step, value)) if np.isfinite(value) else True
        if prune and not at_budget:
            self.pruned_at = step
        self.decided[n] = not (prune or at_budget)
        self.cond.notify_all()

    def done(self, i: int) -> None:
        """Seed i finished (or failed): stop waiting for it."""
        with self.cond:
            self.finished.add(i)
            for n in list(self.pending):
                self._maybe_decide(n)
            self.cond.notify_all()

    def stop_all(self) -> None:
        with self.cond:
            self.abort = True
            self.cond.notify_all()

    @property
    def objective(self) -> float | None:
        return self.values[-1][1] if self.values else None
