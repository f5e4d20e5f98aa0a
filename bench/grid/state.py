"""Cell state read from run folders, and the grid manifest (``<out>/grid.json``).

A cell's state is what its run folder says: ``done`` (manifest ``complete`` at
the budget or beyond: on-policy budgets round up to whole rollouts),
``running`` (manifest ``running`` while the grid's driver is alive),
``interrupted`` (``running``/``interrupted`` with nobody running it; resumable
from its checkpoint when it has one), ``failed`` and ``left`` (no run folder).
"""

from __future__ import annotations

import os
import socket
from pathlib import Path
from typing import Any

from bench.errors import UserError
from bench.io import atomic_write_json, read_json
from bench.runfolder import TEST_EPISODES, ManifestError, RunFolder, RunState  # noqa: F401 - TEST_EPISODES: public here

GRID_MANIFEST = "grid.json"
CellState = RunState  # a cell's state is its run folder's (bench.runfolder)


def cell_state(run_dir: Path, budget: int, driver_alive: bool = False) -> CellState:
    """The cell's state from its run folder (:meth:`bench.runfolder.RunFolder.state`)."""
    return RunFolder(run_dir).state(budget, driver_alive)


def evaluated_episodes(run_dir: Path) -> int:
    """Test episodes already written in the run folder (0 when none or unreadable)."""
    import pandas as pd

    path = RunFolder(run_dir).test_episodes
    if not path.is_file():
        return 0
    try:
        return len(pd.read_csv(path))
    except (OSError, ValueError):
        return 0


def mark_failed(run_dir: Path, spec, error: str) -> None:
    """Record ``error`` in the cell's manifest (status failed); a minimal one if none is readable."""
    folder = RunFolder(run_dir)
    try:
        m = folder.read_manifest()
    except ManifestError:
        m = {"schema": 1, "env": spec.env, "algo": spec.algo, "seed": spec.seed, "preset": spec.preset,
             "timesteps": spec.timesteps, "steps_done": 0, "checkpoint_steps": 0}
    m.update(status="failed", error=error)
    atomic_write_json(folder.manifest_path, m)


# ------------------------------------------------------------------- grid manifest
def read_grid_manifest(out: Path) -> dict[str, Any] | None:
    """``<out>/grid.json``, or None when there is none.  One that is there but unreadable (truncated,
    not a JSON object) is a :class:`UserError`: starting a fresh record over it would lose the grid's
    provenance (its first commit, its dirty flag, every session) without a word."""
    path = Path(out) / GRID_MANIFEST
    if not path.exists():
        return None
    if path.is_dir():
        raise UserError(f"'{path}' is a folder, not the grid's {GRID_MANIFEST}; move it away")
    try:
        data = read_json(path)
        if not isinstance(data, dict):
            raise ValueError(f"it holds a {type(data).__name__}, not a JSON object")
    except (OSError, ValueError) as exc:
        raise UserError(f"grid manifest '{path}' is unreadable ({' '.join(str(exc).split())[:120]}); restore it "
                        f"(e.g. `git checkout -- {path}`), or move it away to start a new record of this grid "
                        f"(its run folders are kept and complete cells are skipped)") from None
    return data


def record_attempt(gm: dict[str, Any], key: str, action: str, status: str | None, error: str | None,
                   steps_done: int | None = None) -> dict[str, Any]:
    """Add one attempt of cell ``key`` to the grid manifest: ``cells[key]`` keeps the latest status,
    the attempt count and, in ``history``, every attempt of every session (the session's index in
    ``sessions``).  Entries written before ``history`` existed keep their fields."""
    from bench.provenance import now_iso

    entry = gm.setdefault("cells", {}).setdefault(key, {"attempts": 0})
    entry["attempts"] = int(entry.get("attempts", 0)) + 1
    entry.update(status=status, error=error)
    entry.setdefault("history", []).append(
        {"session": len(gm.get("sessions", [])) - 1, "action": action, "finished": now_iso(), "status": status,
         "error": error, "steps_done": steps_done})
    return entry


def record_found(gm: dict[str, Any], key: str, state: "CellState") -> None:
    """A cell found complete in its run folder that the grid manifest does not list yet (a record
    started afresh, or cells trained by an older version): listed, with no attempt of this grid."""
    cells = gm.setdefault("cells", {})
    if key not in cells:
        cells[key] = {"attempts": 0, "status": (state.manifest or {}).get("status", "complete"), "error": None,
                      "history": [], "found": f"complete in its run folder at {state.steps_done} steps when "
                                              f"session {len(gm.get('sessions', [])) - 1} started"}


def write_grid_manifest(out: Path, data: dict[str, Any]) -> None:
    atomic_write_json(Path(out) / GRID_MANIFEST, data)


def this_driver() -> dict[str, Any]:
    return {"pid": os.getpid(), "hostname": socket.gethostname()}


def driver_alive(manifest: dict[str, Any] | None) -> bool:
    """Whether the driver recorded in a grid manifest is a live process on this host."""
    driver = (manifest or {}).get("driver") or {}
    if driver.get("hostname") != socket.gethostname() or not driver.get("pid"):
        return False
    try:
        os.kill(int(driver["pid"]), 0)
    except (OSError, ValueError):
        return False
    return True
