"""``bench record``: videos of a run's test episodes or of CTO reference trajectories."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """\
--run DIR: deterministic test episodes of the run's final model, played exactly as
`bench evaluate` plays them (same reset seeds 1000000+i, VecNormalize statistics, the
algorithm's env wrapper), to MP4 and a smaller GIF with the step, return so far and (Laikago)
block height and success burned in, plus a JSON with the episode's numbers.
Default --out: <run>/videos/episode-seed<S>.{mp4,gif,json}.

--buffer DIR: CTO reference trajectories replayed through env.step (Buffer.replay), one clip
per stage (all stages, or --stage K), or --all: one 3x3 grid of every stage.
Default --out: <buffer folder>/videos/.

Headless: MuJoCo through EGL or OSMesa (MUJOCO_GL, chosen automatically when unset), Box2D
through pygame's offscreen driver (SDL_VIDEODRIVER=dummy); encoding by imageio-ffmpeg.
"""


def add_parser(sub) -> argparse.ArgumentParser:
    from bench.commands.flags import add_flag

    p = sub.add_parser("record", help="videos (MP4 + GIF) of test episodes or CTO reference trajectories",
                       description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", type=Path, metavar="DIR", help="a run folder <env>/<algo>/seed<k>/")
    src.add_argument("--buffer", type=Path, metavar="DIR", help="a CTO buffer folder (buffer.npz + buffer.json)")
    p.add_argument("--episodes", type=int, default=1, metavar="K", help="--run: test episodes to record (default 1)")
    add_flag(p, "--reset-seed", type=int, default=None, metavar="S",
             help="--run: reset seed of the first episode, episode i uses S+i (default 1000000, "
                  "bench evaluate's test episode 0)")
    add_flag(p, "--task-param", action="append", default=[], metavar="PARAM=V",
             help="--run: fix a task parameter for every episode, e.g. --task-param height=0.4 (Laikago)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--stage", type=int, default=None, metavar="K", help="--buffer: only stage K")
    which.add_argument("--all", action="store_true", help="--buffer: one 3x3 grid of all stages")
    p.add_argument("--out", type=Path, default=None, metavar="DIR|FILE",
                   help="a name ending in .mp4 (or .gif) is the clip's file, GIF and JSON beside it (several "
                        "clips: -ep<i> / -stage<k> added); anything else is a folder")
    p.add_argument("--size", default="320x240", metavar="WxH", help="frame size (default 320x240)")
    p.add_argument("--no-gif", action="store_true", help="MP4 only")
    p.setting_flags = {"run_dir": "--run"}  # bench.record names the run folder run_dir
    p.set_defaults(func=run)
    return p


def _size(text: str) -> tuple[int, int]:
    from bench.errors import UserError

    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if w < 16 or h < 16 or w % 2 or h % 2:
            raise ValueError
    except ValueError:
        raise UserError(f"--size must be WIDTHxHEIGHT with even numbers of at least 16, e.g. 320x240; "
                        f"got '{text}'") from None
    return w, h


def run(args) -> int:
    import time

    from bench.errors import UserError

    size = _size(args.size)
    t0 = time.perf_counter()
    if args.run is not None:
        if args.stage is not None or args.all:
            raise UserError("--stage and --all go with --buffer; with --run use --episodes and --reset-seed")
        from bench.record import record_run

        clips = record_run(args.run, episodes=args.episodes, seed=args.reset_seed, out=args.out,
                           sets=args.task_param,
                           size=size, gif=not args.no_gif)
    else:
        if args.task_param or args.reset_seed is not None or args.episodes != 1:
            raise UserError("--episodes, --reset-seed and --task-param go with --run; a buffer replays its stored "
                            "trajectories")
        from bench.cto.buffer import load_buffer
        from bench.record import record_buffer

        clips = record_buffer(args.buffer, load_buffer, stage=args.stage, grid=args.all, out=args.out, size=size,
                              gif=not args.no_gif)
    for c in clips:
        i = c.info
        what = (f"return {i['return']:.1f}, length {i['length']}" if "return" in i else
                f"stage {i['stage']} height {i['height']:.2f} m, success {i['is_success']}, "
                f"states match {i['states_match']}" if "stage" in i else f"{len(i['stages'])} stages")
        print(f"wrote {', '.join(str(p) for p in c.paths)} ({c.frames} frames; {what})")
    print(f"{len(clips)} clip(s) in {time.perf_counter() - t0:.1f} s")
    return 0
