"""One grid cell as a task: train the run folder, then its test episodes, in the same worker.

The test episodes are written beside the run (``test_episodes.csv``: the rows
``bench evaluate`` would write for this run, same test seeds), so the grid's
tables are built once at the end from the cells' files and a rerun evaluates
only the cells that changed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.grid.state import TEST_EPISODES


def evaluate_cell(run_dir: Path, episodes: int, root: Path | None = None) -> int:
    """Run ``episodes`` test episodes of the run's final model into ``test_episodes.csv``; its
    ``run_dir`` column names the run relative to ``root`` (the grid's or study's ``--out``;
    :func:`bench.paths.shown_path`)."""
    import pandas as pd

    from bench.evaluate import FIXED_COLUMNS, load_run, run_episodes
    from bench.io import atomic_write_csv
    from bench.paths import shown_path

    run_dir = Path(run_dir)
    run = load_run(run_dir)
    rows = [{"env": run.manifest["env"], "algo": run.manifest["algo"], "seed": run.manifest["seed"],
             "run_dir": shown_path(run_dir, root), **r} for r in run_episodes(run, episodes)]
    df = pd.DataFrame(rows)
    cols = FIXED_COLUMNS + [c for c in df.columns if c not in FIXED_COLUMNS]
    atomic_write_csv(run_dir / TEST_EPISODES, df.reindex(columns=cols))
    return len(df)


def run_cell(spec, test_episodes: int, train: bool = True) -> dict[str, Any]:
    """Train ``spec`` (unless ``train`` is False) and evaluate it; a small summary back."""
    from bench.train import run_dir_for
    from bench.train import train as train_run

    run_dir = run_dir_for(spec)
    if train:
        manifest = train_run(spec).manifest
    else:
        from bench.runfolder import RunFolder

        manifest = RunFolder(run_dir).read_manifest()
    n = evaluate_cell(run_dir, test_episodes, spec.out) if test_episodes else 0
    return {"status": manifest.get("status"), "steps_done": int(manifest.get("steps_done") or 0),
            "wall_time_s": manifest.get("wall_time_s"), "steps_per_s": manifest.get("steps_per_s"),
            "trained": train, "test_episodes": n}
