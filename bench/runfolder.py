"""The run folder, one type: its file names, its manifest, its status and the exists / resume /
force decision (the format: docs/run-folder.md).

``bench train`` writes ``<out>/<env>/<algo>/seed<k>/``; every later stage (evaluate, grid, tune,
report, record, CTO-RL's curves) reads it through :class:`RunFolder`, so the file names live here
only (``tests/test_runfolder.py`` checks that no other module under bench/ names the manifest).

* the paths: :attr:`RunFolder.manifest_path`, ``eval_csv``, ``model``, ``vecnormalize``,
  ``checkpoints``, ``checkpoint_model``, ``test_episodes`` and the lock file beside the folder
  (:attr:`RunFolder.lock`, held by :func:`bench.lock.exclusive`);
* the manifest: :meth:`RunFolder.read_manifest`, the one reader; a missing, unreadable or
  non-object manifest is one :class:`ManifestError` (a ``ValueError``) whose ``cause`` is the
  underlying error, so each stage words its own message as before;
* the status: :meth:`RunFolder.state` (done / running / interrupted / failed / left, what a grid
  does with the folder);
* the exists / resume / force decision: :meth:`RunFolder.exists`, :meth:`RunFolder.exists_error`,
  :meth:`RunFolder.check_new`, and :func:`changed_hyperparams` (what resuming or reusing a folder
  with other hyperparameters is refused for);
* finding runs: :func:`find_runs` (``bench evaluate``'s rule: folders holding a manifest) and
  :func:`candidate_runs` (``bench report``'s: manifest, ``eval.csv`` or a ``seed<k>`` name, so a
  broken run is listed rather than missed).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.errors import UserError
from bench.io import read_json

__all__ = ["MANIFEST", "EVAL_CSV", "MODEL", "VECNORMALIZE", "CHECKPOINTS", "TEST_EPISODES", "ManifestError",
           "RunFolder", "RunState", "candidate_runs", "changed_hyperparams", "find_runs", "jsonish"]

MANIFEST = "manifest.json"
EVAL_CSV = "eval.csv"
MODEL = "model.zip"
VECNORMALIZE = "vecnormalize.pkl"
CHECKPOINTS = "checkpoints"
TEST_EPISODES = "test_episodes.csv"
SEED_DIR = re.compile(r"^seed(\d+)$")


class ManifestError(ValueError):
    """A run folder's manifest is missing, unreadable or not a JSON object.  ``cause``: the
    ``OSError`` / ``ValueError`` of reading it, None when it parsed but is not an object."""

    def __init__(self, message: str, cause: Exception | None = None):
        super().__init__(message)
        self.cause = cause


@dataclass
class RunState:
    """What a run folder says about its run (:meth:`RunFolder.state`)."""

    status: str              # done | running | interrupted | failed | left
    steps_done: int = 0
    timesteps: int | None = None
    checkpoint: bool = False
    error: str | None = None
    manifest: dict[str, Any] | None = None


@dataclass(frozen=True)
class RunFolder:
    path: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))

    # ------------------------------------------------------------------ paths
    @property
    def manifest_path(self) -> Path:
        return self.path / MANIFEST

    @property
    def eval_csv(self) -> Path:
        return self.path / EVAL_CSV

    @property
    def model(self) -> Path:
        return self.path / MODEL

    @property
    def vecnormalize(self) -> Path:
        return self.path / VECNORMALIZE

    @property
    def checkpoints(self) -> Path:
        return self.path / CHECKPOINTS

    @property
    def checkpoint_model(self) -> Path:
        return self.checkpoints / MODEL

    @property
    def test_episodes(self) -> Path:
        return self.path / TEST_EPISODES

    @property
    def lock(self) -> Path:
        """The lock file: beside the folder (``.seed0.lock``), not in it."""
        return self.path.parent / f".{self.path.name}.lock"

    # ------------------------------------------------------------------ contents
    def exists(self) -> bool:
        """Whether there is a run here to resume, reuse or remove: the folder, not empty."""
        return self.path.exists() and any(self.path.iterdir())

    def has_manifest(self) -> bool:
        return self.manifest_path.is_file()

    def has_checkpoint(self) -> bool:
        return self.checkpoint_model.is_file()

    def read_manifest(self) -> dict[str, Any]:
        """The manifest as a mapping; :class:`ManifestError` when missing, unreadable or not an object."""
        try:
            manifest = read_json(self.manifest_path)
        except (OSError, ValueError) as exc:
            raise ManifestError(f"unreadable {MANIFEST} ({exc})", exc) from None
        if not isinstance(manifest, dict):
            raise ManifestError(f"{MANIFEST} is not a JSON object (it holds {type(manifest).__name__})")
        return manifest

    def state(self, budget: int, driver_alive: bool = False) -> RunState:
        """``done`` (manifest ``complete`` at ``budget`` or beyond), ``running`` (manifest ``running``
        while its driver is alive), ``interrupted`` (``running``/``interrupted`` with nobody running
        it, or complete below ``budget``: resumable from its checkpoint when it has one),
        ``failed`` and ``left`` (no run folder)."""
        has_ckpt = self.has_checkpoint()
        if not self.has_manifest():
            return RunState("left" if not self.exists() else "failed", checkpoint=has_ckpt,
                            error=None if not self.path.exists() else f"no {MANIFEST}")
        try:
            m = self.read_manifest()
            status, steps = m["status"], int(m.get("steps_done") or 0)
        except ManifestError as exc:
            return RunState("failed", checkpoint=has_ckpt, error=f"unreadable manifest ({exc.cause or exc})")
        except (ValueError, TypeError, KeyError) as exc:
            return RunState("failed", checkpoint=has_ckpt, error=f"unreadable manifest ({exc})")
        state = RunState(status, steps, m.get("timesteps"), has_ckpt, m.get("error"), m)
        if status == "complete":
            state.status = "done" if steps >= budget else "interrupted"  # a larger budget: extend it
        elif status in ("running", "interrupted"):
            state.status = "running" if status == "running" and driver_alive else "interrupted"
        elif status != "failed":
            state.status = "failed"
            state.error = state.error or f"status {status}"
        return state

    # ------------------------------------------------------------------ exists / resume / force
    def exists_error(self) -> UserError:
        """The one message for a run folder that exists without resume/force: it says what each of
        the two settings would do with this folder."""
        status, m = "", None
        if self.has_manifest():
            try:
                m = self.read_manifest()
                status = f" (status {m.get('status')}, {m.get('steps_done')}/{m.get('timesteps')} steps)"
            except ManifestError:
                m, status = None, " (unreadable manifest)"
        force = "force to delete it and start again from step 0"
        if m is None:
            advice = f"pass {force} (resume needs a readable manifest)"
        elif m.get("status") == "complete":
            advice = f"pass resume with a larger timesteps to extend it, or {force}"
        elif self.has_checkpoint():
            advice = f"pass resume to continue it from its checkpoint at {m.get('checkpoint_steps')} steps, or {force}"
        else:
            advice = f"it has no checkpoint yet, so resume cannot continue it; pass {force}"
        return UserError(f"run folder '{self.path}' already exists{status}; {advice}",
                         settings=["resume", "force", "timesteps"])

    def check_new(self, resume: bool, force: bool) -> None:
        """Raise :meth:`exists_error` when a run is here and neither ``resume`` nor ``force`` says what to do."""
        if self.exists() and not (resume or force):
            raise self.exists_error()


def jsonish(v: Any) -> Any:
    """``v`` as its manifest records it (a JSON round trip; what is not JSON becomes its ``str``)."""
    return json.loads(json.dumps(v, default=str))


def changed_hyperparams(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """The hyperparameters (sorted) whose recorded values differ between ``old`` and ``new``."""
    return [k for k in sorted(set(old) | set(new)) if jsonish(old.get(k)) != jsonish(new.get(k))]


# ---------------------------------------------------------------------- finding runs
def _in_tuning(parts: tuple[str, ...]) -> bool:
    """Inside ``bench tune``'s trial folders (``tune-<study>/``): not the suite's benchmark runs."""
    return any(part.startswith("tune-") for part in parts)


def find_runs(root: Path) -> list[Path]:
    """Every run folder (a folder holding a manifest) under ``root`` (``bench evaluate --runs``);
    ``root`` itself when it is one.  Trial folders of ``bench tune`` are left out: evaluate them by
    pointing ``--runs`` inside."""
    root = Path(root)
    if not root.exists():
        raise UserError(f"runs folder '{root}' does not exist; point it at a folder of run folders "
                        f"(e.g. results/)", settings=["runs"])
    if not root.is_dir():
        raise UserError(f"runs '{root}' is a file, not a folder; point it at a folder of run folders "
                        f"(e.g. results/)", settings=["runs"])
    if RunFolder(root).has_manifest():
        return [root]
    return sorted(p.parent for p in root.rglob(MANIFEST)
                  if CHECKPOINTS not in p.parts and not _in_tuning(p.relative_to(root).parts))


def candidate_runs(root: Path) -> tuple[list[Path], int]:
    """Run folders under ``root`` as ``bench report`` finds them, and how many it left out:
    folders holding a manifest or ``eval.csv``, and folders named ``seed<k>`` (a seed folder
    with neither is a broken run).

    Folders inside a ``tune-<study>/`` folder (``bench tune``'s trials and finals,
    ``<env>/<algo>/tune-<study>/trial<n>/seed<k>``) are not the suite's runs: they
    are skipped and counted, unless ``root`` itself is inside one.
    """
    found = set()
    for name in (MANIFEST, EVAL_CSV):
        for p in root.rglob(name):
            found.add(p.parent)
    for p in root.rglob("seed*"):
        if p.is_dir() and SEED_DIR.match(p.name):
            found.add(p)
    keep, tuning = [], 0
    for d in sorted(found):
        parts = d.relative_to(root).parts
        if CHECKPOINTS in parts:
            continue
        if _in_tuning(parts):
            tuning += 1
            continue
        keep.append(d)
    return keep, tuning
