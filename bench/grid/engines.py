"""The local engine: each cell in its own spawn process (:func:`bench.procs.run_jobs`); the
driver's result handler (:data:`OnResult`) counts every finished cell."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from bench.procs import Job, run_jobs

OnResult = Callable[[Any, bool, Any], Any]
"""What an engine calls for every finished cell: ``on_result(cell, ok, payload)`` with the cell's
summary (``ok``) or its error text; returns the cell to run again (a retry) or None.  The driver
(:func:`bench.grid.run.handle_result` with its counters bound) passes it in, so engines never
import the driver."""


def running_steps(run_dir: Path, budget: int) -> int:
    """Steps a running cell has done, from its Monitor files (finished training episodes)."""
    total = 0
    for path in Path(run_dir).glob("*monitor.csv"):
        try:
            with open(path) as fh:
                next(fh, None)           # the JSON header
                header = next(fh, "").strip().split(",")
                col = header.index("l") if "l" in header else None
                if col is None:
                    continue
                for line in fh:
                    parts = line.split(",")
                    if len(parts) > col:
                        total += int(float(parts[col]))
        except (OSError, ValueError):
            continue
    return min(total, budget)


class LocalEngine:
    name = "local"

    def __init__(self, workers: int):
        self.workers = workers

    def run(self, cells, test_episodes: int, progress, on_result: OnResult) -> None:
        from bench.train import run_dir_for

        running: dict[int, object] = {}

        def job(cell) -> Job:
            return Job(id(cell), "bench.grid.cell:run_cell", (cell.spec, test_episodes, cell.action != "evaluate"),
                       data={"cell": cell})

        def on_start(j: Job) -> None:
            cell = running[j.key] = j.data["cell"]
            if hasattr(progress, "cell_started") and cell.action != "evaluate":
                progress.cell_started(cell.key, running_steps(run_dir_for(cell.spec), cell.budget))
            progress.update(running=len(running))

        def on_done(j: Job, ok: bool, payload) -> Job | None:
            running.pop(j.key, None)
            on_tick(None)
            again = on_result(j.data["cell"], ok, payload)
            return job(again) if again is not None else None

        def on_tick(_jobs) -> None:
            steps = 0
            for c in running.values():
                if c.action == "evaluate":
                    continue
                n = running_steps(run_dir_for(c.spec), c.budget)  # as `bench grid --status` counts them
                steps += n
                if hasattr(progress, "cell_steps"):
                    progress.cell_steps(c.key, n)
            progress.update(running=len(running), running_steps=steps)

        run_jobs([job(c) for c in cells], self.workers, on_done, on_start=on_start,
                 on_tick=on_tick if progress.live_enabled else None)
