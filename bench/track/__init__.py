"""Experiment tracking: ``--track mlflow|wandb`` (``--tracking-uri``) on ``bench train``, ``grid``
and ``tune``.

:data:`TRACKERS` maps each ``track`` value to its :class:`bench.track.base.Tracker` subclass:
:class:`MlflowTracker` (bench.track.mlflow_tracker: params, tags, metrics, the manifest as an
artifact in an MLflow store) and :class:`WandbTracker` (bench.track.wandb_tracker: the same as
wandb config, metrics and a run file, offline by default). Both log what train gives them through
one interface: :func:`check_tracking` in the driver before anything is written, then
:func:`start_tracker` per session, whose ``after_eval`` hook logs each periodic evaluation and whose
``finish`` ends the tracker's run with the session (:func:`bench.train.train`). No SB3, MLflow or
wandb import at module level, so the command line's ``--help`` stays fast.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.errors import UserError
from bench.track.base import Tracker
from bench.track.mlflow_tracker import EXPERIMENT, MlflowTracker, open_experiment, resolve_uri
from bench.track.wandb_tracker import WandbTracker, wandb_dir

__all__ = ["TRACKERS", "EXPERIMENT", "Tracker", "check_tracking", "resolve_uri", "open_experiment", "wandb_dir",
           "MlflowTracker", "WandbTracker", "start_tracker"]

#: ``track`` value -> its tracker; bench.config.TRACKERS names the same, in this order (the flag's choices)
TRACKERS: dict[str, type[Tracker]] = {cls.name: cls for cls in (MlflowTracker, WandbTracker)}


def check_tracking(spec) -> None:
    """UserError (before anything is written) when ``spec.track`` cannot work."""
    if spec.tracking_uri is not None and spec.track is None:
        raise UserError(f"tracking_uri needs track {' or track '.join(TRACKERS)}; add one or leave tracking_uri out",
                        settings=["tracking_uri", "track"])
    if spec.track is None:
        return
    if spec.track not in TRACKERS:
        raise UserError(f"track {spec.track!r} is not a tracker the suite has; use track {' or '.join(TRACKERS)}",
                        settings=["track"])
    TRACKERS[spec.track].check(spec)


def start_tracker(spec, run_dir: Path, hp: dict[str, Any], manifest: dict[str, Any]) -> Tracker | None:
    """The tracker of ``spec.track`` (None without ``--track``)."""
    track = getattr(spec, "track", None)
    return TRACKERS[track](spec, run_dir, hp, manifest) if track is not None else None
