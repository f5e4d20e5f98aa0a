"""The grid's progress display with an ETA per cell.

:class:`bench.progress.Progress` estimates from one pooled steps/s; a grid mixing fast on-policy
cells and slow off-policy ones then shows an ETA of minutes for what takes an hour.  Here each
running cell's remaining steps go at that cell's own rate (steps since it started over the time
since it started), each cell not started yet at the rate of its algorithm in this session (its
finished and running cells), else at the pooled rate; the cells are then spread over the
workers.  The arithmetic is ours (a few lines); the display is :class:`Progress`'s.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from bench.progress import Progress


@dataclass
class _Cell:
    algo: str
    budget: int               # the step count it ends on
    started: float | None = None
    steps0: int = 0           # its steps when it started (a resumed cell's checkpoint)
    steps: int = 0
    rate: float | None = None  # steps/s, once it has trained some
    done: bool = False


class GridProgress(Progress):
    """:class:`Progress` plus :meth:`plan` / :meth:`cell_started` / :meth:`cell_steps` / :meth:`cell_done`."""

    def __init__(self, *args, workers: int = 1, clock=time.monotonic, **kwargs):
        super().__init__(*args, clock=clock, **kwargs)
        self.workers = max(1, int(workers))
        self.cells: dict[str, _Cell] = {}

    def plan(self, key: str, algo: str, budget: int, steps: int = 0) -> None:
        """A cell of this session that trains from ``steps`` to ``budget`` (equal: evaluated only)."""
        self.cells[key] = _Cell(algo, int(budget), steps0=int(steps), steps=int(steps))

    def cell_started(self, key: str, steps: int = 0) -> None:
        c = self.cells.get(key)
        if c is not None:
            c.started, c.done = self.clock(), False
            c.steps0 = c.steps = max(c.steps, int(steps))

    def cell_steps(self, key: str, steps: int) -> None:
        c = self.cells.get(key)
        if c is None or c.started is None:
            return
        c.steps = max(c.steps, int(steps))
        elapsed = self.clock() - c.started
        if elapsed > 0 and c.steps > c.steps0:
            c.rate = (c.steps - c.steps0) / elapsed

    def cell_done(self, key: str) -> None:
        c = self.cells.get(key)
        if c is not None:
            c.done = True

    def _algo_rate(self, algo: str) -> float | None:
        rates = [c.rate for c in self.cells.values() if c.algo == algo and c.rate]
        return sum(rates) / len(rates) if rates else None

    def eta(self) -> float | None:
        if not self.cells:
            return super().eta()
        pooled = self.rate()
        running, queued = [], []
        for c in self.cells.values():
            if c.done:
                continue
            left = max(0, c.budget - c.steps)
            if not left:
                continue
            rate = c.rate or self._algo_rate(c.algo) or (pooled / self.workers if pooled else None)
            if rate is None:
                return None
            (running if c.started is not None else queued).append(left / rate)
        if not running and not queued:
            return 0.0
        return max(max(running, default=0.0), (sum(running) + sum(queued)) / self.workers)
