"""``bench record --buffer``: CTO reference trajectories replayed (:meth:`Buffer.replay`) to clips, one
per stage or a 3 x 3 grid of all stages.  The buffer is loaded by the caller's ``load`` (the command
passes :func:`bench.cto.buffer.load_buffer`), so recording does not import CTO."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

from bench.errors import UserError
from bench.paths import shown_path
from bench.record.captions import caption, tile
from bench.record.clips import GIF_WIDTH, Clip, ClipWriter, numbered_stems, with_ext, out_target
from bench.record.frames import SIZE, FrameRecorder, frame_source
from bench.record.gl import prepare_headless


def record_buffer(buffer_dir, load: Callable[[Path], Any], stage: int | None = None, grid: bool = False,
                  out=None, size: tuple[int, int] = SIZE, gif: bool = True) -> list[Clip]:
    """Replay CTO reference trajectories (:meth:`Buffer.replay`) to clips: one per stage (all
    stages, or ``stage``), or one 3 x 3 grid of all stages (``grid``). Default ``--out``:
    ``<buffer folder>/videos``. ``load(buffer_dir)`` returns the buffer
    (:func:`bench.cto.buffer.load_buffer`, what ``bench record --buffer`` passes)."""
    from bench.io import atomic_write_json, ensure_writable_dir
    from bench.registry import get_env

    buffer_dir = Path(buffer_dir)
    if not buffer_dir.exists():
        raise UserError(f"buffer '{buffer_dir}' does not exist; pass the folder with buffer.npz and buffer.json "
                        f"(e.g. results/cto/hurdle/curricular)", settings=["buffer"])
    buf = load(buffer_dir)
    n = len(buf)
    if stage is not None and not (0 <= stage < n):
        raise UserError(f"stage {stage}: not in this buffer, which has stages 0-{n - 1} "
                        f"(heights {', '.join(f'{h:g}' for h in buf.heights)} m)", settings=["stage"])
    folder, base = out_target(out, (buffer_dir if buffer_dir.is_dir() else buffer_dir.parent) / "videos")
    entry = get_env(buf.env_id)
    backend = prepare_headless(entry.family)
    ensure_writable_dir(folder)
    stages = list(range(n)) if stage is None else [stage]
    names = [f"{buf.task}-stage{k}-height{buf.heights[k]:g}" for k in stages]
    stems = [folder / name for name in names] if base is None else numbered_stems(base, [f"stage{k}" for k in stages])
    tile_size = size  # a grid tiles 3 x 3 frames of this size
    env = buf.make_env()
    fps = float(env.unwrapped.metadata.get("render_fps") or 30)
    per_stage: dict[int, list[np.ndarray]] = {}
    replays = {}
    try:
        frames = frame_source(env, entry.family, tile_size)
    except BaseException:
        env.close()
        raise
    try:
        for k in stages:
            st = buf.manifest["stages"][k]
            fs = int(st.get("first_success_step", -1))
            got: list[np.ndarray] = []

            def sink(ep, t, ret, info, frame, k=k, fs=fs, got=got):
                ok = "yes" if info.get("is_success") else "no"
                got.append(caption(frame, [f"CTO {buf.task}  stage {k}  height {buf.heights[k]:.2f} m",
                                           f"step {t}  t {t * env.unwrapped.dt:.2f} s  return {ret:.1f}",
                                           f"success {ok}" + (f" (first at step {fs})" if fs >= 0 else "")]))

            recorder = FrameRecorder(env, frames, sink)
            replays[k] = buf.replay(k, env=recorder)
            per_stage[k] = got
    finally:
        frames.close()
        env.close()

    def meta(k):
        r = replays[k]
        return {"stage": k, "height": float(buf.heights[k]), "length": int(buf.arrays["length"][k]),
                "is_success": bool(r["is_success"]), "states_match": bool(r["states_match"]),
                "first_success_step": int(buf.arrays["first_success_step"][k]), "frames": len(per_stage[k])}

    common = {"buffer": shown_path(buffer_dir), "task": buf.task, "env": buf.env_id, "fps": fps, "backend": backend}
    clips = []
    if grid:
        stem = folder / f"{buf.task}-stages-grid" if base is None else base
        T = max(len(v) for v in per_stage.values())
        w = ClipWriter(stem, fps, gif=gif, gif_width=min(3 * GIF_WIDTH, 480))
        try:
            for t in range(T):
                w.add(tile([per_stage[k][min(t, len(per_stage[k]) - 1)] for k in stages], cols=3))
        except BaseException:
            w.abort()
            raise
        paths = w.close()
        info = {**common, "stages": [meta(k) for k in stages], "frames": w.n, "layout": "3 columns, stage order"}
        atomic_write_json(with_ext(stem, ".json"), info)
        return [Clip(paths + [with_ext(stem, ".json")], w.n, info)]
    for k, stem in zip(stages, stems):
        w = ClipWriter(stem, fps, gif=gif)
        try:
            for f in per_stage[k]:
                w.add(f)
        except BaseException:
            w.abort()
            raise
        paths = w.close()
        info = {**common, **meta(k)}
        atomic_write_json(with_ext(stem, ".json"), info)
        clips.append(Clip(paths + [with_ext(stem, ".json")], w.n, info))
    return clips
