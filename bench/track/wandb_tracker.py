"""``--track wandb``: one Weights & Biases run per training session, offline unless the user says
otherwise (``WANDB_MODE``), so no network is needed; ``wandb sync`` uploads it later.

* config: the resolved hyperparameters (the manifest's ``hyperparams``, as they are) and, under
  ``bench``, env, algo, seed, preset, git commit, host, hyperparameter file, run folder, the budget
  and evaluation settings and each hyperparameter's source; the run's tags are env, algo, preset,
  its group ``<env>/<algo>`` (the seeds of one cell), its name ``<env>/<algo>/seed<k>``;
* metrics: every periodic evaluation at its step (:func:`bench.track.base.new_evaluations`, the
  values MLflow gets);
* the final manifest as a run file (copied into the run's ``files/``); the run ends with exit code 0
  (complete, stopped), 1 (failed) or 255 (interrupted, wandb's own code for Ctrl-C). The manifest
  records the run under ``tracking`` (mode, project, id, folder).

Where it goes (one rule): wandb's ``dir`` is ``--tracking-uri`` (a folder), else ``$WANDB_DIR``,
else the runs root (:func:`bench.io.output_root`); wandb writes the run to
``<dir>/wandb/offline-run-<time>-<id>/``. ``WANDB_MODE``, ``WANDB_SILENT`` (default: silent) and
``WANDB_PROJECT`` (default ``bench``) are the user's when set. wandb's console capture, system
metrics, code and git collection are off (the manifest has the commit and host).

wandb's service process (``wandb-core``) belongs to the process, not to one run: the run is
finished here; the service ends with the process (wandb's exit hook; it also watches its parent),
so a library user's own wandb runs in the same process are left alone (``reinit="create_new"``).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

from bench.errors import UserError
from bench.io import atomic_path, ensure_writable_dir, output_root
from bench.paths import shown_path
from bench.track.base import Tracker, budget, describe

PROJECT = "bench"
_EXIT = {"complete": 0, "stopped": 0, "failed": 1, "interrupted": 255}


def wandb_dir(tracking_uri: str | None) -> Path:
    """wandb's ``dir`` for ``--tracking-uri`` (the module docstring's rule), absolute."""
    if tracking_uri is not None and "://" in tracking_uri:
        raise UserError(f"tracking_uri '{tracking_uri}' is a URI; with track wandb it is the folder wandb "
                        "writes its runs in (a wandb server is set with WANDB_BASE_URL and WANDB_MODE=online)",
                        settings=["tracking_uri"])
    folder = tracking_uri or os.environ.get("WANDB_DIR") or output_root()
    return Path(folder).resolve()


class WandbTracker(Tracker):
    """Logs a training session of ``run_dir`` to wandb (see the module docstring)."""

    name, module, label = "wandb", "wandb", "wandb"
    install = "`pip install wandb` (or `pip install -e .[wandb]`)"

    run: Any = None  # the wandb Run, from start()

    @classmethod
    def check_store(cls, spec) -> None:
        ensure_writable_dir(wandb_dir(spec.tracking_uri), "tracking_uri")

    def start(self) -> None:
        import wandb

        spec, m = self.spec, self.manifest
        bench = {**describe(spec, self.run_dir, m), **budget(spec, m),
                 "hyperparams_sources": m.get("hyperparams_sources")}
        settings = wandb.Settings(console="off", x_disable_stats=True, save_code=False, disable_git=True,
                                  disable_job_creation=True,
                                  **({} if "WANDB_SILENT" in os.environ else {"silent": True}))
        self.run = wandb.init(dir=str(wandb_dir(spec.tracking_uri)), mode=os.environ.get("WANDB_MODE") or "offline",
                              project=os.environ.get("WANDB_PROJECT") or PROJECT,
                              name=f"{spec.env}/{spec.algo}/seed{spec.seed}", group=f"{spec.env}/{spec.algo}",
                              tags=[spec.env, spec.algo, spec.preset], config={**m["hyperparams"], "bench": bench},
                              reinit="create_new", settings=settings)
        self.run_id = self.run.id
        self.manifest["tracking"] = {"backend": "wandb", "mode": self.run.settings.mode,
                                     "project": self.run.project, "run_id": self.run_id,
                                     "dir": shown_path(Path(self.run.dir).parent)}

    def log(self, evaluations: list[tuple[int, dict[str, float]]]) -> None:
        for step, values in evaluations:
            self.run.log(values, step=step, commit=True)

    def end(self, manifest_path: Path, status: str) -> None:
        if manifest_path.is_file():  # a copy in the run's files/: wandb would link to the run folder's
            copy = Path(self.run.dir) / manifest_path.name
            with atomic_path(copy) as tmp:
                shutil.copyfile(manifest_path, tmp)
            self.run.save(str(copy), base_path=self.run.dir, policy="now")
        self.run.finish(exit_code=_EXIT.get(status, 1))
