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
* the exists / resume / force decision: :meth:`RunFolder.decide` (new, restart, done or resume, or
  the one-line refusal), the one rule of ``bench train``, ``bench grid``'s cells and ``bench tune``'s
  final runs, which differ only in what they do with a run the rule will not continue (its
  ``restart`` policy, :data:`RESTART`); :meth:`RunFolder.exists_error`, :meth:`RunFolder.check_new`
  and :func:`changed_hyperparams` (what resuming or reusing a folder with other hyperparameters is
  refused for);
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

__all__ = ["MANIFEST", "EVAL_CSV", "MODEL", "VECNORMALIZE", "CHECKPOINTS", "TEST_EPISODES", "DEFAULT_BACKEND",
           "RESTART", "Decision", "ManifestError", "Refusal", "RunFolder", "RunState", "Wanted", "candidate_runs",
           "changed_hyperparams", "find_runs", "jsonish", "manifest_backend"]

MANIFEST = "manifest.json"
EVAL_CSV = "eval.csv"
MODEL = "model.zip"
VECNORMALIZE = "vecnormalize.pkl"
CHECKPOINTS = "checkpoints"
TEST_EPISODES = "test_episodes.csv"
SEED_DIR = re.compile(r"^seed(\d+)$")
DEFAULT_BACKEND = "sb3"  # what a manifest without "backend" was trained with (bench.backend)

#: What :meth:`RunFolder.decide` does with a run it will not continue (a refusal), per caller:
#: ``never``: ``bench train --resume``, the user asked to continue this run, so every refusal is an
#: error saying what ``--force`` would do; ``unfinished``: ``bench grid``, which always resumes: a run
#: that never finished and cannot be continued (no readable manifest, no recorded hyperparameters,
#: no checkpoint yet) starts again from step 0, since nothing finished is lost, and any other refusal
#: (other hyperparameters or backend, more steps than the budget, a complete run below the budget
#: with no checkpoint to extend) is an error, never a silent mix or a deleted result; ``any``:
#: ``bench tune --final-test``, whose final folders are the study's own derived runs (no --force):
#: one the rule will not continue or reuse is stale and is retrained from step 0.
RESTART = ("never", "unfinished", "any")


class ManifestError(ValueError):
    """A run folder's manifest is missing, unreadable or not a JSON object.  ``cause``: the
    ``OSError`` / ``ValueError`` of reading it, None when it parsed but is not an object."""

    def __init__(self, message: str, cause: Exception | None = None):
        super().__init__(message)
        self.cause = cause


class Refusal(UserError):
    """A run :meth:`RunFolder.decide` will not continue; ``unfinished``: the run never finished and
    cannot be continued (what ``restart="unfinished"`` starts again)."""

    def __init__(self, message: str, unfinished: bool = False, settings: tuple[str, ...] | list[str] = ()):
        super().__init__(message, settings=settings)
        self.unfinished = unfinished


@dataclass(frozen=True)
class Wanted:
    """The run a caller wants in a folder: what :meth:`RunFolder.decide` compares the manifest with."""

    env: str
    algo: str
    seed: int
    timesteps: int                 # the budget asked for
    target: int                    # the step count it ends on (whole rollouts: bench.train.rounded_budget)
    hyperparams: dict[str, Any]    # fully resolved
    backend: str = DEFAULT_BACKEND


@dataclass(frozen=True)
class Decision:
    """:meth:`RunFolder.decide`'s answer: ``new`` (nothing there), ``restart`` (remove it, train
    from step 0), ``done`` (complete at the budget: nothing to train) or ``resume`` (from its
    checkpoint, or extend); ``manifest``: the old one, for done and resume."""

    action: str
    manifest: dict[str, Any] | None = None


def manifest_backend(manifest: dict[str, Any]) -> str:
    """The backend a run folder's manifest records (``sb3`` for manifests written before it)."""
    return str(manifest.get("backend") or DEFAULT_BACKEND)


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

    def decide(self, want: Wanted, *, resume: bool = False, force: bool = False, restart: str = "never") -> Decision:
        """The exists / resume / force decision for training ``want`` here; one rule for every caller.

        Nothing here: ``new``; ``force``: ``restart``; neither ``resume`` nor ``force``:
        :meth:`exists_error`.  With ``resume`` the old run is continued only when its manifest says
        the same env, algo, seed, backend and hyperparameters: ``done`` when it is complete at the
        budget (``timesteps`` to ``target`` steps), else ``resume`` from its checkpoint (a complete run
        below the budget is extended); a run with more steps than ``target`` or with no checkpoint is
        refused.  A refusal is a :class:`Refusal` unless ``restart`` (:data:`RESTART`, the
        callers' one difference, on purpose) makes it a ``restart``.  Writes nothing."""
        if restart not in RESTART:
            raise ValueError(f"restart must be one of {RESTART}, got {restart!r}")
        if not self.exists():
            return Decision("new")
        if force:
            return Decision("restart")
        if not resume:
            raise self.exists_error()
        try:
            return self._continue(want)
        except Refusal as refusal:
            if restart == "any" or (restart == "unfinished" and refusal.unfinished):
                return Decision("restart")
            raise

    def _continue(self, want: Wanted) -> Decision:
        """``done`` or ``resume`` for ``want``, or the :class:`Refusal` that says why not."""
        if not self.has_manifest():
            raise Refusal(f"cannot resume: '{self.path}' has no {MANIFEST}; use force to start it again", True,
                          ["force"])
        try:
            old = self.read_manifest()
        except ManifestError as exc:
            raise Refusal(f"cannot resume: {self.manifest_path} is unreadable ({exc.cause or 'not a JSON object'}); "
                          f"use force", True, ["force"]) from None
        where = f"cannot resume '{self.path}'"
        for key in ("env", "algo", "seed"):
            if old.get(key) != getattr(want, key):
                raise Refusal(f"{where}: it was run with {key}={old.get(key)!r}, not {getattr(want, key)!r}")
        if manifest_backend(old) != want.backend:
            raise Refusal(f"{where}: it was trained with backend {manifest_backend(old)}, not {want.backend}; "
                          f"pass backend {manifest_backend(old)} to continue it", settings=["backend"])
        old_hp = old.get("hyperparams")
        changed = changed_hyperparams(old_hp or {}, want.hyperparams)
        if changed:
            k = changed[0]
            raise Refusal(f"{where}: hyperparameter '{k}' was {(old_hp or {}).get(k)!r}, now {want.hyperparams.get(k)!r}; "
                          f"resume with the same settings or use force", not isinstance(old_hp, dict), ["force"])
        done = int(old.get("steps_done") or 0)
        if old.get("status") == "complete" and want.timesteps <= done <= want.target:
            return Decision("done", old)
        if done > want.target:
            raise Refusal(f"{where} to {want.timesteps} steps: it already has {done}; pass timesteps >= {done}",
                          settings=["timesteps"])
        if not self.has_checkpoint():
            raise Refusal(f"{where}: it stopped ({old.get('status')}) at {done} steps before its first checkpoint "
                          f"(taken every {old.get('checkpoint_freq')} steps and every "
                          f"{old.get('checkpoint_minutes', '?')} min); force starts it again from step 0",
                          old.get("status") != "complete", ["force"])
        return Decision("resume", old)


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
