"""A stage's result, its checkpoints and the resume check of ``bench cto`` (split out of :mod:`bench.cto.optimize`).

Each finished stage is ``stages/stage_KK.npz`` (atomic); ``settings.json`` holds the settings a
resume must match; ``stages/stage_KK.partial.pkl`` is a stage's mid-run optimiser state.
"""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from bench.errors import UserError


@dataclass
class StageResult:
    stage: int
    height: float
    best_params: np.ndarray
    best_objective: float
    is_success: bool
    first_success_iteration: int | None
    iterations: int
    evaluations: int
    wall_s: float
    final_sigma: float
    history: list[dict] = field(default_factory=list)

    def summary(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k not in ("best_params", "history")}
        return d


def _stage_path(out: Path, k: int) -> Path:
    return out / "stages" / f"stage_{k:02d}.npz"


def _partial_path(out: Path, k: int) -> Path:
    return out / "stages" / f"stage_{k:02d}.partial.pkl"


def save_stage(out: Path, r) -> None:
    from bench.io import atomic_path

    meta = json.dumps(r.summary())
    hist = json.dumps(r.history)
    buf = io.BytesIO()
    np.savez(buf, best_params=r.best_params, meta=np.array(meta), history=np.array(hist))
    with atomic_path(_stage_path(out, r.stage)) as tmp:
        tmp.write_bytes(buf.getvalue())


def load_stage(out: Path, k: int):
    """Stage k's checkpoint as a :class:`StageResult`, or None."""
    p = _stage_path(out, k)
    if not p.exists():
        return None
    with np.load(p) as z:
        meta = json.loads(str(z["meta"]))
        hist = json.loads(str(z["history"]))
        params = z["best_params"].copy()
    return StageResult(best_params=params, history=hist, **meta)


def check_resume(out: Path, mode: str, cfg, extra: dict | None = None) -> None:
    """Refuse to resume into a folder that holds a run with other settings."""
    from bench.io import atomic_write_json, read_json

    p = out / "settings.json"
    want = {"mode": mode, **cfg.settings(), **(extra or {})}
    if p.exists():
        have = read_json(p)
        if have != want:
            diff = sorted(k for k in set(have) | set(want) if have.get(k) != want.get(k))
            raise UserError(f"{out} holds a {have.get('mode')} run with other settings ({', '.join(diff)}); "
                            f"use another out or the same settings to resume", settings=["out"])
    else:
        atomic_write_json(p, want)
