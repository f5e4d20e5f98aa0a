"""What every tracker of ``--track`` shares: :class:`Tracker`, the interface train calls, and what
a tracker logs (:func:`describe`, :func:`budget`, :func:`new_evaluations`).

A tracker is built by :func:`bench.track.start_tracker` when a session starts (a plain object, no
tracker call yet, so building it cannot fail), starts its run at the first evaluation
(:meth:`Tracker.start`, which records the run in the manifest under ``tracking``), logs each
evaluation through the ``on_eval`` hook of the periodic evaluation (:meth:`Tracker.after_eval`) and
ends its run with the session (:meth:`Tracker.finish`). A tracker that fails warns and stops
logging: the run folder has everything, whatever the tracker does.
"""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path
from typing import Any, Callable, ClassVar

from bench.errors import BenchWarning, UserError
from bench.runfolder import RunFolder

OnEval = Callable[[int, Any], Any]  # bench.callbacks.OnEval, without importing SB3 here

SUCCESS = "is_success"  # bench.callbacks.SUCCESS_COLUMN (not imported: track sits below callbacks)


def describe(spec, run_dir: Path, manifest: dict[str, Any]) -> dict[str, Any]:
    """What names a session (MLflow's tags, wandb's ``bench`` config): env, algo, seed, preset, git
    commit, host, hyperparameter file, run folder, and ``tune.*`` (bench tune's study and trial)."""
    m = manifest
    return {"env": spec.env, "algo": spec.algo, "seed": spec.seed, "preset": spec.preset,
            "git_commit": m.get("git_commit"), "host": (m.get("host") or {}).get("hostname"),
            "hyperparams_file": str(spec.hyperparams_file or ""), "run_dir": str(run_dir),
            **{f"tune.{k}": v for k, v in (m.get("tune") or {}).items()}}


def budget(spec, manifest: dict[str, Any]) -> dict[str, Any]:
    """The budget and evaluation settings logged beside the hyperparameters."""
    return {"timesteps": spec.timesteps, "eval_freq": manifest.get("eval_freq"),
            "eval_episodes": manifest.get("eval_episodes")}


def new_evaluations(run_dir: Path, logged: set[int]) -> list[tuple[int, dict[str, float]]]:
    """``(step, metrics)`` of each evaluation in eval.csv whose step is not in ``logged`` (added to
    it), in step order: ``eval/mean_return``, ``eval/mean_length`` and, where the env reports
    success, ``eval/success_rate`` (the TensorBoard names, :data:`bench.callbacks.EVAL_SCALARS`)."""
    import pandas as pd

    path = RunFolder(run_dir).eval_csv
    df = pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["timesteps"])
    out = []
    for step, rows in df.groupby("timesteps"):
        if int(step) in logged:
            continue
        values = {"eval/mean_return": rows["return"].mean(), "eval/mean_length": rows["length"].mean()}
        if SUCCESS in rows and rows[SUCCESS].notna().any():
            values["eval/success_rate"] = rows[SUCCESS].dropna().astype(bool).mean()
        out.append((int(step), {k: float(v) for k, v in values.items()}))
        logged.add(int(step))
    return out


class Tracker:
    """One tracker run per training session of ``run_dir``. A subclass names its tracker
    (:attr:`name`, the ``track`` value; :attr:`module`, the package it imports; :attr:`label`;
    :attr:`install`) and implements :meth:`check_store`, :meth:`start`, :meth:`log` and :meth:`end`."""

    name: ClassVar[str]
    module: ClassVar[str]
    label: ClassVar[str]
    install: ClassVar[str]

    def __init__(self, spec, run_dir: Path, hp: dict[str, Any], manifest: dict[str, Any]):
        self.spec, self.run_dir, self.hp, self.manifest = spec, Path(run_dir), hp, manifest
        self.logged: set[int] = set()
        self.started = False
        self.run_id: str | None = None
        self.ended = False

    @classmethod
    def check(cls, spec) -> None:
        """UserError (before anything is written) when the package is missing or the store unusable."""
        if importlib.util.find_spec(cls.module) is None:
            raise UserError(f"track {cls.name} needs {cls.label}; install it with {cls.install}", settings=["track"])
        cls.check_store(spec)

    @classmethod
    def check_store(cls, spec) -> None:
        """Open (or create) the store of ``spec.tracking_uri`` once, in the driver; UserError when it cannot."""
        raise NotImplementedError

    def start(self) -> None:
        """Start the tracker's run (set :attr:`run_id`) and record it in ``manifest["tracking"]``."""
        raise NotImplementedError

    def log(self, evaluations: list[tuple[int, dict[str, float]]]) -> None:
        """Log :func:`new_evaluations`' ``(step, metrics)``, each at its step."""
        raise NotImplementedError

    def end(self, manifest_path: Path, status: str) -> None:
        """Attach the final manifest and end the run with the session's ``status``."""
        raise NotImplementedError

    def after_eval(self, on_eval: OnEval | None) -> OnEval:
        """``on_eval`` for :class:`bench.callbacks.OnEvalHook` (the child of the periodic
        evaluation): log the new evaluation, then call the run's own ``on_eval`` (tuning's pruning)."""

        def logged_then(timesteps: int, returns):
            if not self.ended:
                try:
                    self.flush()
                except Exception as exc:  # noqa: BLE001 - a store error must not end a long training run
                    self.ended = True  # no further logging this session; the run folder has everything
                    warnings.warn(f"--track {self.name}: logging stopped at step {timesteps} ({type(exc).__name__}: "
                                  f"{' '.join(str(exc).split())[:200]}); eval.csv keeps every evaluation",
                                  BenchWarning, stacklevel=2)
            return on_eval(timesteps, returns) if on_eval is not None else None

        return logged_then

    def flush(self) -> None:
        """Log the evaluations in eval.csv not logged yet, each at its step (a resumed session's new
        run gets the curve from step 0); the run starts at the first call."""
        if not self.started:
            self.start()
            self.started = True
        evaluations = new_evaluations(self.run_dir, self.logged)
        if evaluations:
            self.log(evaluations)

    def finish(self, manifest_path: Path, status: str) -> None:
        """End the run with the session: last evaluations, the manifest, the status. A tracker
        that fails here warns: the run folder is complete whatever the tracker does."""
        if self.ended:
            return
        self.ended = True
        try:
            self.flush()
            self.end(Path(manifest_path), status)
        except Exception as exc:  # noqa: BLE001 - any store error; the training result stands
            warnings.warn(f"--track {self.name}: could not finish {self.label} run {self.run_id} "
                          f"({type(exc).__name__}: {exc})", BenchWarning, stacklevel=2)
