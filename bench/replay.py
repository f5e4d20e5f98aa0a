"""Save and load the filled part of an SB3 replay buffer (off-policy checkpoints)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.io import atomic_path

__all__ = ["REPLAY_BUFFER", "save_replay_buffer", "load_replay_buffer"]

REPLAY_BUFFER = "replay_buffer.npz"


def _buffer_arrays(buffer) -> dict[str, np.ndarray]:
    """The buffer's per-transition arrays (first axis = buffer_size), flattened for dict spaces."""
    out = {}
    for name, value in vars(buffer).items():
        if isinstance(value, np.ndarray) and value.ndim and value.shape[0] == buffer.buffer_size:
            out[name] = value
        elif isinstance(value, dict):
            for k, v in value.items():
                if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == buffer.buffer_size:
                    out[f"{name}/{k}"] = v
    return out


def save_replay_buffer(buffer, path: Path) -> None:
    """Save only the filled part of an SB3 replay buffer (``pos`` rows, or all when
    full) as an uncompressed ``.npz``.  SB3's ``save_replay_buffer`` pickles the
    whole pre-allocated buffer (200 MB for 1M Hopper transitions however few it
    holds); no library call saves a prefix, hence this hand-written pair."""
    n = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {name: a[:n] for name, a in _buffer_arrays(buffer).items()}
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, __pos=np.int64(buffer.pos), __full=np.bool_(buffer.full), **arrays)


def load_replay_buffer(buffer, path: Path) -> None:
    """Fill ``buffer`` (already allocated by the model) from :func:`save_replay_buffer`'s file."""
    targets = _buffer_arrays(buffer)
    with np.load(path) as data:
        for name in data.files:
            if name.startswith("__"):
                continue
            stored = data[name]
            targets[name][: len(stored)] = stored
        buffer.pos = int(data["__pos"])
        buffer.full = bool(data["__full"])
