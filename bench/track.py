"""Experiment tracking: ``--track mlflow`` (``--tracking-uri``) on ``bench train``.

One MLflow run per training session, written through :class:`mlflow.tracking.MlflowClient` (no
global active run, so several runs in one process stay apart):

* params: the resolved hyperparameters (lists and mappings as JSON), the budget and the
  evaluation settings;
* tags: env, algo, seed, preset, git commit, host, the hyperparameter file and the run folder;
* metrics: every periodic evaluation at its step, as ``eval/mean_return``, ``eval/mean_length``
  and, where the env reports success, ``eval/success_rate`` (the TensorBoard names,
  :data:`bench.callbacks.EVAL_SCALARS`), from the rows eval.csv gets;
* the run's final manifest as an artifact; the run ends FINISHED, FAILED or KILLED with the
  session.  The manifest records the MLflow run under ``tracking``.

The default store is local and offline: ``<output_root>/mlruns/`` with an SQLite database
(``mlflow.db``) and the artifacts beside it (``artifacts/``): MLflow 3 refuses new runs in its
plain-folder file store unless ``MLFLOW_ALLOW_FILE_STORE=true``, and points to SQLite.  A
``file:`` URI given with ``--tracking-uri`` is honoured (with that opt-out set for this
process); a path without a scheme is a folder holding such an SQLite store.

:class:`MlflowTracker` hooks into training's existing callback: the ``on_eval`` function the
periodic evaluation's :class:`bench.callbacks.OnEvalHook` calls after each evaluation (wrapping
the run's own, e.g. tuning's pruning) reads the new rows of eval.csv; ``finish`` is called when
the session ends (:func:`bench.train.train`).  No SB3 or MLflow import at module level, so the
command line's ``--help`` stays fast.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

from typing import Callable

from bench.config import TRACKERS
from bench.errors import BenchWarning, UserError
from bench.runfolder import RunFolder

OnEval = Callable[[int, Any], Any]  # bench.callbacks.OnEval, without importing SB3 here

__all__ = ["TRACKERS", "EXPERIMENT", "check_tracking", "resolve_uri", "open_experiment",
           "MlflowTracker", "start_tracker"]

EXPERIMENT = "bench"
_STATUS = {"complete": "FINISHED", "stopped": "FINISHED", "failed": "FAILED", "interrupted": "KILLED"}


def check_tracking(spec) -> None:
    """UserError (before anything is written) when ``spec.track`` cannot work."""
    if spec.tracking_uri is not None and spec.track is None:
        raise UserError("tracking_uri needs track mlflow; add track mlflow or leave tracking_uri out",
                        settings=["tracking_uri", "track"])
    if spec.track is None:
        return
    if spec.track not in TRACKERS:
        raise UserError(f"track {spec.track!r} is not a tracker the suite has; use track {' or '.join(TRACKERS)}",
                        settings=["track"])
    import importlib.util

    if importlib.util.find_spec("mlflow") is None:
        raise UserError("track mlflow needs MLflow; install it with `pip install mlflow-skinny` "
                        "(or `pip install -e .[mlflow]`)", settings=["track"])
    uri = resolve_uri(spec.tracking_uri)[0]
    if uri not in _PREPARED:  # the store made once, by the driver, before any worker writes to it
        try:
            open_experiment(spec.tracking_uri)
        except Exception as exc:  # noqa: BLE001 - MLflow's own errors for a store it cannot open
            raise UserError(f"tracking_uri {uri}: MLflow cannot open this store ({type(exc).__name__}: "
                            f"{' '.join(str(exc).split())[:200]}); pass another URI or folder",
                            settings=["tracking_uri"]) from None
        _PREPARED.add(uri)


_PREPARED: set[str] = set()


def open_experiment(tracking_uri: str | None):
    """``(MlflowClient, experiment id of EXPERIMENT)`` in the store of ``--tracking-uri``, both
    created when missing."""
    from mlflow.tracking import MlflowClient

    uri, artifacts = resolve_uri(tracking_uri)
    if uri.startswith("file:"):
        os.environ.setdefault("MLFLOW_ALLOW_FILE_STORE", "true")  # the user named a file store
    if uri.startswith("sqlite:///"):
        Path(uri[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(EXPERIMENT)
    return client, exp.experiment_id if exp else client.create_experiment(EXPERIMENT, artifact_location=artifacts)


def resolve_uri(uri: str | None) -> tuple[str, str | None]:
    """``(tracking URI, artifact location of a new experiment or None)`` for ``--tracking-uri``."""
    if uri is not None and "://" not in uri and not uri.startswith("file:"):
        folder = Path(uri)
    elif uri is None:
        from bench.io import output_root

        folder = output_root() / "mlruns"
    else:
        return uri, None
    folder = folder.resolve()
    if folder.exists() and not folder.is_dir():
        raise UserError(f"tracking_uri '{uri}' is a file, not a folder; pass a folder or an MLflow URI",
                        settings=["tracking_uri"])
    return f"sqlite:///{folder / 'mlflow.db'}", (folder / "artifacts").as_uri()


def _param(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, default=str)


class MlflowTracker:
    """Logs a training session of ``run_dir`` to MLflow (see the module docstring).  Plain object,
    no MLflow call until the first evaluation (or :meth:`finish`), so building it cannot fail."""

    def __init__(self, spec, run_dir: Path, hp: dict[str, Any], manifest: dict[str, Any]):
        self.spec, self.run_dir, self.hp, self.manifest = spec, Path(run_dir), hp, manifest
        self.logged: set[int] = set()
        self.client = None
        self.run_id: str | None = None
        self.ended = False

    def after_eval(self, on_eval: OnEval | None) -> OnEval:
        """``on_eval`` for :class:`bench.callbacks.OnEvalHook` (the child of the periodic
        evaluation): log the new evaluation, then call the run's own ``on_eval`` (tuning's pruning)."""

        def logged_then(timesteps: int, returns):
            if not self.ended:
                try:
                    self.flush()
                except Exception as exc:  # noqa: BLE001 - a store error must not end a long training run
                    self.ended = True  # no further logging this session; the run folder has everything
                    warnings.warn(f"--track mlflow: logging stopped at step {timesteps} ({type(exc).__name__}: "
                                  f"{' '.join(str(exc).split())[:200]}); eval.csv keeps every evaluation",
                                  BenchWarning, stacklevel=2)
            return on_eval(timesteps, returns) if on_eval is not None else None

        return logged_then

    def start(self) -> None:
        from mlflow.entities import Param

        uri = resolve_uri(self.spec.tracking_uri)[0]
        self.client, exp_id = open_experiment(self.spec.tracking_uri)
        m, spec = self.manifest, self.spec
        tags = {"env": spec.env, "algo": spec.algo, "seed": str(spec.seed), "preset": spec.preset,
                "git_commit": str(m.get("git_commit")), "host": str((m.get("host") or {}).get("hostname")),
                "hyperparams_file": str(spec.hyperparams_file or ""), "bench.run_dir": str(self.run_dir),
                "mlflow.runName": f"{spec.env}/{spec.algo}/seed{spec.seed}",
                **{f"tune.{k}": str(v) for k, v in (m.get("tune") or {}).items()}}  # bench tune's study, trial
        self.run_id = self.client.create_run(exp_id, tags=tags).info.run_id
        params = {**{k: _param(v) for k, v in self.hp.items()}, "timesteps": str(spec.timesteps),
                  "eval_freq": str(m.get("eval_freq")), "eval_episodes": str(m.get("eval_episodes"))}
        items = [Param(k, v) for k, v in sorted(params.items())]
        for i in range(0, len(items), 100):  # MLflow takes at most 100 params per batch
            self.client.log_batch(self.run_id, params=items[i:i + 100])
        m["tracking"] = {"backend": "mlflow", "tracking_uri": uri, "experiment": EXPERIMENT, "run_id": self.run_id}

    def flush(self) -> None:
        """Log the evaluations in eval.csv not logged yet, each at its step (a resumed session's new
        MLflow run gets the curve from step 0)."""
        import pandas as pd
        from mlflow.entities import Metric

        success = "is_success"  # bench.callbacks.SUCCESS_COLUMN (not imported: track sits below callbacks)

        if self.client is None:
            self.start()
        path = RunFolder(self.run_dir).eval_csv
        df = pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["timesteps"])
        metrics, now = [], _now_ms()
        for step, rows in df.groupby("timesteps"):
            if int(step) in self.logged:
                continue
            values = {"eval/mean_return": rows["return"].mean(), "eval/mean_length": rows["length"].mean()}
            if success in rows and rows[success].notna().any():
                values["eval/success_rate"] = rows[success].dropna().astype(bool).mean()
            metrics += [Metric(k, float(v), now, int(step)) for k, v in values.items()]
            self.logged.add(int(step))
        for i in range(0, len(metrics), 1000):
            self.client.log_batch(self.run_id, metrics=metrics[i:i + 1000])

    def finish(self, manifest_path: Path, status: str) -> None:
        """End the MLflow run with the session: last evaluations, the manifest artifact, the status.
        A tracker that fails here warns: the run folder is complete whatever the tracker does."""
        if self.ended:
            return
        self.ended = True
        try:
            self.flush()
            if Path(manifest_path).is_file():
                self.client.log_artifact(self.run_id, str(manifest_path))
            self.client.set_terminated(self.run_id, status=_STATUS.get(status, "FAILED"))
        except Exception as exc:  # noqa: BLE001 - any store error; the training result stands
            warnings.warn(f"--track mlflow: could not finish MLflow run {self.run_id} "
                          f"({type(exc).__name__}: {exc})", BenchWarning, stacklevel=2)


def _now_ms() -> int:
    import time

    return int(time.time() * 1000)


def start_tracker(spec, run_dir: Path, hp: dict[str, Any], manifest: dict[str, Any]) -> MlflowTracker | None:
    """The tracker of ``spec.track`` (None without ``--track``)."""
    return MlflowTracker(spec, run_dir, hp, manifest) if getattr(spec, "track", None) == "mlflow" else None
