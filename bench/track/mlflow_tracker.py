"""``--track mlflow``: one MLflow run per training session, written through
:class:`mlflow.tracking.MlflowClient` (no global active run, so several runs in one process stay apart):

* params: the resolved hyperparameters (lists and mappings as JSON), the budget and the
  evaluation settings;
* tags: env, algo, seed, preset, git commit, host, the hyperparameter file and the run folder;
* metrics: every periodic evaluation at its step (:func:`bench.track.base.new_evaluations`);
* the run's final manifest as an artifact; the run ends FINISHED, FAILED or KILLED with the
  session.  The manifest records the MLflow run under ``tracking``.

The default store is local and offline: ``<output_root>/mlruns/`` with an SQLite database
(``mlflow.db``) and the artifacts beside it (``artifacts/``): MLflow 3 refuses new runs in its
plain-folder file store unless ``MLFLOW_ALLOW_FILE_STORE=true``, and points to SQLite.  A
``file:`` URI given with ``--tracking-uri`` is honoured (with that opt-out set for this
process); a path without a scheme is a folder holding such an SQLite store.  No MLflow import at
module level, so the command line's ``--help`` stays fast.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from bench.errors import UserError
from bench.track.base import Tracker, budget, describe

EXPERIMENT = "bench"
_STATUS = {"complete": "FINISHED", "stopped": "FINISHED", "failed": "FAILED", "interrupted": "KILLED"}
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


def _now_ms() -> int:
    import time

    return int(time.time() * 1000)


class MlflowTracker(Tracker):
    """Logs a training session of ``run_dir`` to MLflow (see the module docstring)."""

    name, module, label = "mlflow", "mlflow", "MLflow"
    install = "`pip install mlflow-skinny` (or `pip install -e .[mlflow]`)"

    client: Any = None  # the MlflowClient, from start()

    @classmethod
    def check_store(cls, spec) -> None:
        uri = resolve_uri(spec.tracking_uri)[0]
        if uri in _PREPARED:  # the store made once, by the driver, before any worker writes to it
            return
        try:
            open_experiment(spec.tracking_uri)
        except Exception as exc:  # noqa: BLE001 - MLflow's own errors for a store it cannot open
            raise UserError(f"tracking_uri {uri}: MLflow cannot open this store ({type(exc).__name__}: "
                            f"{' '.join(str(exc).split())[:200]}); pass another URI or folder",
                            settings=["tracking_uri"]) from None
        _PREPARED.add(uri)

    def start(self) -> None:
        from mlflow.entities import Param

        uri = resolve_uri(self.spec.tracking_uri)[0]
        self.client, exp_id = open_experiment(self.spec.tracking_uri)
        spec = self.spec
        tags = {("bench.run_dir" if k == "run_dir" else k): str(v)
                for k, v in describe(spec, self.run_dir, self.manifest).items()}
        tags["mlflow.runName"] = f"{spec.env}/{spec.algo}/seed{spec.seed}"
        self.run_id = self.client.create_run(exp_id, tags=tags).info.run_id
        params = {**{k: _param(v) for k, v in self.hp.items()},
                  **{k: str(v) for k, v in budget(spec, self.manifest).items()}}
        items = [Param(k, v) for k, v in sorted(params.items())]
        for i in range(0, len(items), 100):  # MLflow takes at most 100 params per batch
            self.client.log_batch(self.run_id, params=items[i:i + 100])
        self.manifest["tracking"] = {"backend": "mlflow", "tracking_uri": uri, "experiment": EXPERIMENT,
                                     "run_id": self.run_id}

    def log(self, evaluations: list[tuple[int, dict[str, float]]]) -> None:
        from mlflow.entities import Metric

        now = _now_ms()
        metrics = [Metric(k, v, now, step) for step, values in evaluations for k, v in values.items()]
        for i in range(0, len(metrics), 1000):
            self.client.log_batch(self.run_id, metrics=metrics[i:i + 1000])

    def end(self, manifest_path: Path, status: str) -> None:
        if manifest_path.is_file():
            self.client.log_artifact(self.run_id, str(manifest_path))
        self.client.set_terminated(self.run_id, status=_STATUS.get(status, "FAILED"))
