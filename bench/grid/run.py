"""Run a grid: plan the cells from their run folders, run what is left on an engine, build the tables.

Rerunning the same command is always safe: complete cells (at their budget
rounded to whole rollouts) are skipped and only re-evaluated when their test
episodes are missing; interrupted cells resume from their checkpoints; failed
ones start again; a cell that fails for a reason other than bad input is
retried up to ``retries`` times in the same session.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

from bench.errors import UserError
from bench.grid.spec import Grid, budget_note
from bench.grid.state import (GRID_MANIFEST, TEST_EPISODES, CellState, cell_state, driver_alive,
                              evaluated_episodes, mark_failed, read_grid_manifest, record_attempt, record_found,
                              this_driver, write_grid_manifest)
from bench.lock import FOLDER_LOCK, exclusive
from bench.paths import shown_path
from bench.runfolder import RunFolder, changed_hyperparams, jsonish, manifest_backend


@dataclass
class Cell:
    spec: Any                # RunSpec with resume/force set for the action
    budget: int              # the step count a complete run ends on (rounded)
    state: CellState
    action: str              # skip | evaluate | train | resume | restart
    attempt: int = 1

    @property
    def key(self) -> str:
        return f"{self.spec.env}/{self.spec.algo}/seed{self.spec.seed}"

    @property
    def label(self) -> str:
        return f"{self.spec.env} {self.spec.algo} seed{self.spec.seed}"


def plan(grid: Grid, out: Path, force: bool = False, alive: bool = False, status_only: bool = False) -> list[Cell]:
    """What each cell needs, by the run folder's rule (:meth:`bench.runfolder.RunFolder.decide` with
    ``restart="unfinished"``: the grid always resumes, and starts again only a run that never
    finished and cannot be continued); raises UserError for a cell trained with other
    hyperparameters, for one the rule refuses, and (unless ``status_only``: ``bench grid --status``
    reports it) for a cell a live grid is training."""
    from bench.config import resolve_hyperparams
    from bench.registry import get_algo
    from bench.train import rounded_budget, run_dir_for

    cells = []
    for spec in grid.specs(out):
        hp = resolve_hyperparams(spec.algo, spec.env, spec.preset, None, spec.overrides)
        budget = rounded_budget(get_algo(spec.algo), hp, spec.timesteps)
        rd = run_dir_for(spec)
        state = cell_state(rd, budget, driver_alive=alive)
        old_hp = (state.manifest or {}).get("hyperparams")
        if not force and isinstance(old_hp, dict) and state.status != "left":
            changed = changed_hyperparams(old_hp, hp)
            if changed:
                k = changed[0]
                raise UserError(f"cell '{rd}' was trained with {k}={old_hp.get(k)!r}, the grid now gives "
                                f"{jsonish(hp.get(k))!r}; use another out, or force to retrain the grid",
                                settings=["out", "force"])
            if manifest_backend(state.manifest) != spec.backend:  # bench.backend: another class's model
                raise UserError(f"cell '{rd}' was trained with backend {manifest_backend(state.manifest)}, the grid "
                                f"now gives {spec.backend}; use another out, or force to retrain the grid",
                                settings=["backend", "out", "force"])
        if state.status == "running" and not force:
            if not status_only:
                raise UserError(f"cell '{rd}' is being trained by a running grid (see `bench grid --status`); "
                                f"wait for it or stop that command first")
            action = "running"
        elif status_only:  # --status / --tables report the folders' state and train nothing: no decision
            action = {"done": "skip", "left": "train"}.get(state.status, state.status)
        else:
            action, spec = decide(spec, hp, force=force)
            if action == "skip" and evaluated_episodes(rd) < grid.test_episodes:
                action = "evaluate"
        cells.append(Cell(spec, budget, state, action))
    return cells


def decide(spec, hp: dict[str, Any], force: bool = False) -> tuple[str, Any]:
    """A cell's action (train | restart | skip | resume) and its RunSpec, by the run folder's rule
    (:meth:`bench.runfolder.RunFolder.decide`, ``restart="unfinished"``); a refusal is the UserError."""
    from bench.registry import get_algo
    from bench.train import run_dir_for, wanted

    want = wanted(spec, get_algo(spec.algo), hp)
    decision = RunFolder(run_dir_for(spec)).decide(want, resume=True, force=force, restart="unfinished")
    if decision.action == "new":
        return "train", replace(spec, resume=False, force=False)
    if decision.action == "restart":
        return ("train" if force else "restart"), replace(spec, resume=False, force=True)
    return ("skip" if decision.action == "done" else "resume"), replace(spec, resume=True, force=False)


# -------------------------------------------------------------------------- status
def status_lines(grid: Grid, out: Path) -> list[str]:
    """``bench grid --status``: one line per cell and the totals."""
    manifest = read_grid_manifest(out)
    cells = plan(grid, out, alive=driver_alive(manifest), status_only=True) if out.exists() else plan(grid, out)
    lines = [f"grid {grid.name} in {shown_path(out)}" + (f" (started at commit {manifest.get('git_commit')})"
                                             if manifest else " (not started)")]
    counts = {"done": 0, "running": 0, "failed": 0, "left": 0}
    steps = 0
    for c in cells:
        s = c.state
        group = {"done": "done", "running": "running", "failed": "failed"}.get(s.status, "left")
        counts[group] += 1
        done = cell_steps(c)
        steps += done
        note = {"interrupted": f" (interrupted; {'resumes from checkpoint' if s.checkpoint else 'restarts'})",
                "failed": f" ({s.error})" if s.error else ""}.get(s.status, "")
        lines.append(f"  {c.label:<34} {s.status:<11} {done:>9,}/{c.budget:,} steps{note}")
    total = sum(c.budget for c in cells)
    lines.append(f"done {counts['done']}, running {counts['running']}, failed {counts['failed']}, "
                 f"left {counts['left']} of {len(cells)} cells; {steps:,}/{total:,} steps")
    return lines


def cell_steps(cell: Cell) -> int:
    """The steps a cell has done, counted as the live line counts them: a running cell's from its
    Monitor files (its manifest says only its last checkpoint), any other's from its manifest."""
    from bench.grid.engines import running_steps
    from bench.train import run_dir_for

    steps = min(cell.state.steps_done, cell.budget)
    if cell.state.status == "running":
        steps = max(steps, running_steps(run_dir_for(cell.spec), cell.budget))
    return steps


# ----------------------------------------------------------------------------- run
def check_tree(allow_dirty: bool) -> tuple[str | None, bool]:
    from bench.provenance import git_commit

    commit = git_commit()
    dirty = bool(commit and commit.endswith("-dirty"))
    if dirty and not allow_dirty:
        raise UserError(f"the suite's git tree has uncommitted changes ({commit}); commit them so every run "
                        f"of the grid records one commit, or pass allow_dirty (the grid is then marked dirty)",
                        settings=["allow_dirty"])
    return commit, dirty


def run_grid(grid: Grid, out: Path, report: Path, *, workers: int = 2, retries: int = 1, engine: str = "local",
             address: str | None = None, force: bool = False, allow_dirty: bool = False,
             quiet: bool = False, stream=None, track: dict[str, Any] | None = None) -> int:
    """Train and evaluate what the grid still needs, then write the tables; the exit status back.
    ``track`` (``{"track": "mlflow", "tracking_uri": ...}``) goes into every cell's RunSpec."""
    from bench.io import ensure_writable_dir
    from bench.track import check_tracking

    stream = stream or sys.stdout
    if workers < 1:
        raise UserError(f"workers must be >= 1, got {workers}", settings=["workers"])
    if retries < 0:
        raise UserError(f"retries must be >= 0, got {retries}", settings=["retries"])
    if track:
        check_tracking(replace(grid.specs(out)[0], **track))
    commit, dirty = check_tree(allow_dirty)
    out, report = Path(out), Path(report)
    read_grid_manifest(out)  # a corrupt grid.json is an error before anything is created
    runner = _engine(engine, address, workers)  # fails fast (ray missing, cluster unreachable), before any folder
    ensure_writable_dir(out, "out")
    with exclusive(out / FOLDER_LOCK, str(out)):  # one driver per grid folder, for the whole run
        return _run_locked(grid, out, report, commit, dirty, workers, retries, engine, runner, force, quiet, stream,
                           track)


def _run_locked(grid: Grid, out: Path, report: Path, commit, dirty: bool, workers: int, retries: int, engine: str,
                runner, force: bool, quiet: bool, stream, track: dict[str, Any] | None = None) -> int:
    from bench.grid.eta import GridProgress
    from bench.io import ensure_writable_dir
    from bench.provenance import command_line, host_info, now_iso

    previous = read_grid_manifest(out)
    cells = [replace(c, spec=replace(c.spec, **(track or {}))) for c in plan(grid, out, force=force)]
    ensure_writable_dir(report, "report_dir")

    session = {"started": now_iso(), "git_commit": commit, "dirty": dirty, "engine": engine,
               "workers": workers, "host": host_info().get("hostname"), "command": command_line()}
    gm = previous or {"schema": 1, "git_commit": commit, "dirty": dirty, "started": session["started"],
                      "sessions": [], "cells": {}}
    gm.update(grid=grid.to_dict(), driver=this_driver())
    gm["dirty"] = bool(gm.get("dirty")) or dirty
    gm["sessions"] = [*gm.get("sessions", []), session]
    if gm.get("git_commit") != commit:
        gm.setdefault("other_commits", [])
        if commit not in gm["other_commits"]:
            gm["other_commits"].append(commit)
    for c in cells:
        if c.action == "skip":
            record_found(gm, c.key, c.state)
    write_grid_manifest(out, gm)

    todo = [c for c in cells if c.action != "skip"]
    n_train = sum(c.action != "evaluate" for c in todo)
    say = (lambda m: None) if quiet else (lambda m: print(m, file=stream, flush=True))
    if dirty:  # loud even with --quiet
        print(f"WARNING: uncommitted changes in the suite's tree ({commit}); this grid is marked dirty in "
              f"{shown_path(out)}/grid.json", file=sys.stderr, flush=True)
    say(f"grid {grid.name}: {len(grid.envs)} env(s) x {len(grid.algos)} algo(s) x {len(grid.seeds)} seed(s) = "
        f"{len(cells)} cells; {len(cells) - len(todo)} complete, {n_train} to train, "
        f"{len(todo) - n_train} to evaluate; engine {engine}, {workers if engine == 'local' else 'cluster'} "
        f"worker(s); out {shown_path(out)}")

    failures: dict[str, str] = {}
    progress = GridProgress(len(cells), total_steps=sum(c.budget for c in cells), unit="cells", quiet=quiet,
                            stream=stream, workers=workers)
    done_steps = sum(c.budget for c in cells if c.action in ("skip", "evaluate"))
    progress.skip(len(cells) - len(todo), steps=done_steps)  # cells to evaluate only: steps done, cell not
    for c in todo:
        start = c.budget if c.action == "evaluate" else (0 if c.action in ("train", "restart") else
                                                         min(c.state.steps_done, c.budget))
        progress.plan(c.key, c.spec.algo, c.budget, start)
    try:
        with progress:
            runner.run(todo, grid.test_episodes, progress,
                       partial(handle_result, retries=retries, progress=progress, failures=failures, gm=gm))
    finally:
        gm["driver"] = None
        session["finished"] = now_iso()
        write_grid_manifest(out, gm)
    return _tables(grid, cells, out, report, failures, say)


def _engine(name: str, address: str | None, workers: int):
    if name == "local":
        if address:
            raise UserError("address is for engine ray; drop it or pass engine ray", settings=["address", "engine"])
        from bench.grid.engines import LocalEngine

        return LocalEngine(workers)
    if name == "ray":
        from bench.grid.ray_engine import RayEngine

        return RayEngine(address or "auto")
    raise UserError(f"unknown engine '{name}': use local or ray", settings=["engine"])


def finished_line(cell: Cell, result: dict[str, Any]) -> str:
    what = "trained" if result.get("trained") else "evaluated"
    sps = result.get("steps_per_s")
    # wall_time_s sums every session, steps_per_s is the last session's (docs/run-folder.md): say so
    rate = f", last session {sps:.0f} steps/s" if isinstance(sps, (int, float)) and result.get("trained") else ""
    wall = result.get("wall_time_s")
    wall = f" in {wall:.1f} s" if isinstance(wall, (int, float)) and result.get("trained") else ""
    return (f"{cell.label}: {result.get('status')} {result.get('steps_done')} steps ({what}{wall}{rate}), "
            f"{result.get('test_episodes')} test episodes")


def handle_result(cell: Cell, ok: bool, payload: Any, retries: int, progress, failures: dict,
                  gm: dict) -> Cell | None:
    """Count a finished cell; return the retry cell when it failed for a retryable reason."""
    from bench.train import run_dir_for

    if hasattr(progress, "cell_done"):
        progress.cell_done(cell.key)
    if ok:
        record_attempt(gm, cell.key, cell.action, payload.get("status"), None, payload.get("steps_done"))
        failures.pop(cell.key, None)
        progress.finish(finished_line(cell, payload), steps=0 if cell.action == "evaluate" else cell.budget)
        return None
    error = str(payload)
    rd = run_dir_for(cell.spec)
    if error.startswith("worker "):
        mark_failed(rd, cell.spec, error)
    record_attempt(gm, cell.key, cell.action, "failed", error)
    retryable = not error.startswith("error: ")
    again = _retry(cell) if retryable and cell.attempt <= retries else None
    if again is not None:
        progress.line(f"{cell.label}: FAILED ({error}); retry {cell.attempt}/{retries}")
        return again
    failures[cell.key] = error
    progress.finish(f"{cell.label}: FAILED ({error})", failed=True)
    return None


def _retry(cell: Cell) -> Cell | None:
    """The next attempt of a failed cell, by the run folder's rule on what the attempt left (None
    when the rule now refuses the folder: the cell fails with the first error)."""
    from bench.config import resolve_hyperparams
    from bench.train import run_dir_for

    state = cell_state(run_dir_for(cell.spec), cell.budget)
    if cell.action == "evaluate":
        return Cell(cell.spec, cell.budget, state, "evaluate", cell.attempt + 1)
    hp = resolve_hyperparams(cell.spec.algo, cell.spec.env, cell.spec.preset, None, cell.spec.overrides)
    try:
        action, spec = decide(cell.spec, hp)
    except UserError:
        return None
    action = "evaluate" if action == "skip" else action  # trained to its budget: its test episodes failed
    return Cell(spec, cell.budget, state, action, cell.attempt + 1)


def interim_tables(grid: Grid, out: Path, report: Path, say=print) -> int:
    """``bench grid --tables``: the tables of the cells complete so far, written to ``report``;
    trains and evaluates nothing, so it is safe beside a running grid.  Cells not complete
    (or without their test episodes) are listed in ``skipped.csv`` with where they stand."""
    from bench.io import ensure_writable_dir
    from bench.train import run_dir_for

    manifest = read_grid_manifest(out)
    if manifest is None:
        raise UserError(f"no grid has run in '{out}' yet (no {GRID_MANIFEST}); start it with the same "
                        f"command without tables, or pass the out it ran with", settings=["tables", "out"])
    cells = plan(grid, out, alive=driver_alive(manifest), status_only=True)
    pending = {}
    for c in cells:
        if c.state.status != "done":
            pending[c.key] = f"not complete yet ({c.state.status}, {c.state.steps_done:,}/{c.budget:,} steps)"
        elif grid.test_episodes and evaluated_episodes(run_dir_for(c.spec)) < grid.test_episodes:
            pending[c.key] = "trained, test episodes not played yet"
    ensure_writable_dir(report, "report_dir")
    return _tables(grid, cells, out, report, {}, say, pending=pending)


def _tables(grid: Grid, cells: list[Cell], out: Path, report: Path, failures: dict[str, str], say,
            pending: dict[str, str] | None = None) -> int:
    import pandas as pd

    from bench.tables import aggregate_table, write_tables
    from bench.train import run_dir_for

    pending = pending or {}
    frames, skipped = [], []
    for c in cells:
        rd = run_dir_for(c.spec)
        if c.key in failures or c.key in pending:
            skipped.append((shown_path(rd, out), failures.get(c.key) or pending[c.key]))
            continue
        path = rd / TEST_EPISODES
        if grid.test_episodes and path.is_file():
            df = pd.read_csv(path)
            df["run_dir"] = shown_path(rd, out)
            frames.append(df.head(grid.test_episodes) if "episode" not in df else
                          df[df["episode"] < grid.test_episodes])
        elif grid.test_episodes:
            skipped.append((shown_path(rd, out), "no test episodes"))
    episodes = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    notes = budget_note(grid)
    kind = ("a SMOKE budget, not a benchmark result: it measures warm-up, not the algorithms"
            if grid.smoke_budget else "the grid's budget")
    from bench.io import atomic_write_text
    from bench.tables import staged

    # the whole set (tables and grid_budget.md) through one staging folder, under the report folder's lock
    with exclusive(report / FOLDER_LOCK, str(report), "report_dir"), staged(report) as staging:
        if grid.test_episodes:
            write_tables(episodes, staging, skipped)
        atomic_write_text(staging / "grid_budget.md", f"Budget of grid {grid.name}: {kind}\n\n"
                          + "".join(f"* {line}\n" for line in notes))
    if len(episodes):
        say("")
        say(aggregate_table(episodes).to_markdown(index=False, floatfmt=".1f"))
    say("")
    say(f"budget ({kind}); test return over {grid.test_episodes} episodes per model:")
    for line in notes:
        say(f"  {line}")
    ok = len(cells) - len(failures) - len(pending)
    say(f"\n{ok}/{len(cells)} cells complete; run folders in {shown_path(out)}/, tables in {shown_path(report)}/")
    if pending:
        say(f"{len(pending)} cell(s) not in these tables yet (in {shown_path(report)}/skipped.csv): "
            + "; ".join(f"{k} {v}" for k, v in pending.items()))
    if failures:
        say("failed cells: " + "; ".join(f"{k} ({v})" for k, v in failures.items()))
        return 1
    return 0

