"""``bench record --run``: deterministic test episodes of a run's final model, played exactly as
``bench evaluate`` plays them (:func:`bench.evaluate.run_episodes`), to captioned clips."""

from __future__ import annotations

from pathlib import Path

from bench.errors import UserError
from bench.paths import shown_path
from bench.record.captions import caption
from bench.record.clips import Clip, ClipWriter, numbered_stems, with_ext, out_target
from bench.record.frames import SIZE, FrameRecorder, frame_source, render_mode_for
from bench.record.gl import prepare_headless


def parse_sets(items: list[str] | None, entry) -> dict[str, float]:
    """``["height=0.4"]`` -> {"height": 0.4}, checked against the env's task parameters and ranges."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not entry.task_params:
            raise UserError(f"task_param {item}: {entry.id} has no task parameters; drop task_param",
                            settings=["task_param"])
        if not sep or name not in entry.task_params:
            raise UserError(f"task_param {item}: not a task parameter of {entry.id}; use one of "
                            f"{', '.join(f'{k}=V' for k in entry.task_params)}", settings=["task_param"])
        lo, hi = entry.task_params[name]
        try:
            v = float(value)
        except ValueError:
            raise UserError(f"task_param {item}: '{value}' is not a number; e.g. task_param {name}={hi}",
                            settings=["task_param"]) from None
        if not (lo <= v <= hi):
            raise UserError(f"task_param {item}: {name} must be in [{lo}, {hi}]", settings=["task_param"])
        out[name] = v
    return out


def clip_name(seed: int, sets: dict[str, float] | None = None) -> str:
    """File stem of the clip of the test episode reset with ``seed`` (what the report looks for)."""
    return f"episode-seed{seed}" + "".join(f"-{k}{v:g}" for k, v in (sets or {}).items())


def _out_stems(out: Path | None, run_dir: Path, seed: int, episodes: int, sets: dict[str, float]) -> list[Path]:
    """One file stem per episode: ``--out`` a folder (default ``<run>/videos``) or a ``.mp4``/``.gif`` file."""
    folder, base = out_target(out, run_dir / "videos")
    if base is not None:
        return numbered_stems(base, [f"ep{i}" for i in range(episodes)])
    return [folder / clip_name(seed + i, sets) for i in range(episodes)]


def record_run(run_dir, episodes: int = 1, seed: int | None = None, out=None, sets: list[str] | None = None,
               size: tuple[int, int] = SIZE, gif: bool = True) -> list[Clip]:
    """Record ``episodes`` deterministic test episodes of a run's final model (reset seeds seed + i,
    default bench evaluate's 1000000 + i), exactly as bench evaluate plays them."""
    from bench.evaluate import TEST_SEED_BASE, load_run, read_manifest, run_episodes
    from bench.io import atomic_write_json, ensure_writable_dir
    from bench.registry import get_algo, get_env
    from bench.runfolder import MANIFEST, RunFolder

    run_dir = Path(run_dir)
    if episodes <= 0:
        raise UserError(f"episodes must be positive, got {episodes}", settings=["episodes"])
    seed = TEST_SEED_BASE if seed is None else int(seed)
    if seed < 0:
        raise UserError(f"reset_seed must be >= 0 (a reset seed; episode i uses seed + i), got {seed}",
                        settings=["reset_seed"])
    folder = RunFolder(run_dir)
    if not folder.has_manifest():
        raise UserError(f"run_dir '{run_dir}' is not a run folder (no {MANIFEST}); pass a folder "
                        f"<env>/<algo>/seed<k>/ written by bench train", settings=["run_dir"])
    # cheap checks first, then the GL backend (before anything imports MuJoCo), then the model
    try:
        manifest = read_manifest(run_dir)
        if not folder.model.is_file():
            raise ValueError("no final model.zip")
    except ValueError as exc:
        raise UserError(f"cannot record {run_dir}: {exc}; train it to the end with bench train") from None
    entry = get_env(manifest["env"])
    options = parse_sets(sets, entry)
    stems = _out_stems(out, run_dir, seed, episodes, options)
    backend = prepare_headless(entry.family)
    try:
        run = load_run(run_dir)
    except ValueError as exc:
        raise UserError(f"cannot record {run_dir}: {exc}; train it to the end with bench train") from None
    ensure_writable_dir(stems[0].parent)
    hp = run.manifest.get("hyperparams") or {}
    env = get_algo(run.manifest["algo"]).wrap_env(entry.make(render_mode=render_mode_for(entry.family)), hp,
                                                  entry, training=False)
    fps = float(env.unwrapped.metadata.get("render_fps") or round(1 / getattr(env.unwrapped, "dt", 0.02)))
    title = f"{entry.id}  {run.manifest['algo']}  seed {run.manifest['seed']}"
    writers: dict[int, ClipWriter] = {}

    def sink(ep, t, ret, info, frame):
        if ep not in writers:
            writers[ep] = ClipWriter(stems[ep], fps, gif=gif)
        lines = [title, f"test reset seed {seed + ep}   step {t}   return {ret:.1f}"]
        if entry.task_params:
            params = "  ".join(f"{k} {float(info[k]):.2f}" for k in entry.task_params if k in info)
            lines.append(params + (f"   success {'yes' if info.get('is_success') else 'no'}"
                                   if "is_success" in info else ""))
        writers[ep].add(caption(frame, lines))

    try:
        frames = frame_source(env, entry.family, size)
    except BaseException:
        env.close()
        raise
    recorder = FrameRecorder(env, frames, sink)
    try:
        rows = run_episodes(run, episodes, options=options or None, seed_base=seed, env=recorder)
    except BaseException:
        for w in writers.values():
            w.abort()
        raise
    finally:
        frames.close()
        recorder.close()
    clips = []
    for i, row in enumerate(rows):
        paths = writers[i].close()
        info = {"run_dir": shown_path(run_dir), "env": entry.id, "algo": run.manifest["algo"],
                "seed": run.manifest["seed"], "reset_seed": seed + i, "options": options, **row,
                "frames": writers[i].n, "fps": fps, "size": list(size), "gif_every": writers[i].k,
                "backend": backend, "files": [p.name for p in paths]}
        atomic_write_json(with_ext(stems[i], ".json"), info)
        clips.append(Clip(paths + [with_ext(stems[i], ".json")], writers[i].n, info))
    return clips
