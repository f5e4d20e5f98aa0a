"""Clip files: MP4 through imageio's ffmpeg plugin and a smaller GIF with Pillow (:class:`ClipWriter`,
written under temporary names and renamed), the naming of ``--out`` (a folder, or a ``.mp4``/``.gif``
file that names the clip) and :class:`Clip`, what a recording returns."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bench.errors import UserError

GIF_WIDTH = 240  # the GIF is a smaller copy at about GIF_FPS
GIF_FPS = 12.5


# ------------------------------------------------------------------------------- clips
def with_ext(stem: Path, ext: str) -> Path:
    """``stem`` + ``ext`` (stems may hold dots, e.g. height0.4, that with_suffix would cut)."""
    return stem.with_name(stem.name + ext)


def gif_step(fps: float, gif_fps: float = GIF_FPS) -> int:
    """Keep every k-th frame in the GIF so that it plays at about ``gif_fps``."""
    return max(1, round(fps / gif_fps))


def gif_frame_ms(fps: float, k: int) -> int:
    """Display time of one GIF frame that stands for ``k`` frames at ``fps`` (GIF counts in 10 ms)."""
    return max(10, 10 * round(100 * k / fps))


_TEMP = re.compile(r"^\..+\.(\d+)\.tmp\.(mp4|gif)$")


def _temp_name(path: Path) -> Path:
    """The hidden name a clip file is written under before its rename: it names this process, so
    that a later recording can tell a killed writer's leftover from a live writer's file."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")


def sweep_stale_temps(folder: Path) -> list[Path]:
    """Delete the temporary clip files in ``folder`` whose writing process is gone (a ``kill -9``
    of bench record leaves one; SIGTERM and Ctrl-C clean up themselves). Returns what it deleted."""
    gone = []
    for f in Path(folder).glob(".*.tmp.*"):
        m = _TEMP.match(f.name)
        if m and not _alive(int(m.group(1))):
            f.unlink(missing_ok=True)
            gone.append(f)
    return gone


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


class ClipWriter:
    """Streams frames to ``<stem>.mp4`` and keeps a smaller, sparser copy for ``<stem>.gif``.

    The GIF keeps every :func:`gif_step`-th frame at ``gif_width`` (at most the frame's width);
    Pillow merges identical consecutive GIF frames into one longer frame. Both files are
    written to temporary names and renamed on :meth:`close`; :meth:`abort` leaves nothing.
    """

    def __init__(self, stem: Path, fps: float, gif: bool = True, gif_width: int = GIF_WIDTH):
        import imageio.v2 as iio

        self.mp4, self.gif = with_ext(stem, ".mp4"), (with_ext(stem, ".gif") if gif else None)
        self.fps, self.gif_width, self.n = float(fps), gif_width, 0
        self.k = gif_step(fps)
        self.gif_frames: list = []
        sweep_stale_temps(self.mp4.parent)
        self.mp4.with_name(f".{self.mp4.name}.tmp.mp4").unlink(missing_ok=True)  # older versions' name, no PID
        self._tmp = _temp_name(self.mp4)
        try:
            self._writer = iio.get_writer(self._tmp, format="FFMPEG", mode="I", fps=self.fps, codec="libx264",
                                          pixelformat="yuv420p", quality=6, macro_block_size=8,
                                          ffmpeg_log_level="error")
        except (ImportError, RuntimeError) as exc:
            raise UserError(f"cannot encode MP4 ({exc}); pip install 'imageio[ffmpeg]'") from None

    def add(self, frame: np.ndarray) -> None:
        self._writer.append_data(frame)
        if self.gif is not None and self.n % self.k == 0:
            from PIL import Image

            img = Image.fromarray(frame)
            w = min(self.gif_width, frame.shape[1])
            self.gif_frames.append(img.resize((w, max(2, round(frame.shape[0] * w / frame.shape[1]))),
                                              Image.BILINEAR))
        self.n += 1

    def close(self) -> list[Path]:
        self._writer.close()
        os.replace(self._tmp, self.mp4)
        paths = [self.mp4]
        if self.gif is not None and self.gif_frames:
            pal = [f.convert("P", palette=1, colors=64) for f in self.gif_frames]  # 1 = adaptive palette
            tmp = _temp_name(self.gif)
            try:
                pal[0].save(tmp, format="GIF", save_all=True, append_images=pal[1:], loop=0,
                            duration=gif_frame_ms(self.fps, self.k), optimize=False, disposal=1)
                os.replace(tmp, self.gif)
            finally:
                tmp.unlink(missing_ok=True)
            paths.append(self.gif)
        return paths

    def abort(self) -> None:
        try:
            self._writer.close()
        finally:
            if self._tmp.exists():
                self._tmp.unlink()


# ------------------------------------------------------------------------------ --out
def check_out(folder: Path) -> None:
    """UserError unless ``folder`` exists as a writable folder or could be made (creates nothing:
    the folder is made only once rendering works, so a failed command leaves no empty folder)."""
    p = Path(folder).absolute()
    while not p.exists():
        p = p.parent
    if not p.is_dir() or not os.access(p, os.W_OK | os.X_OK):
        raise UserError(f"cannot write to output folder '{folder}' ({p} is not a writable folder); "
                        f"choose a writable out", settings=["out"])


def out_target(out: Path | None, default: Path) -> tuple[Path, Path | None]:
    """``(folder, file stem or None)`` of ``--out``, one rule for ``--run`` and ``--buffer``: an
    ``--out`` ending in ``.mp4`` or ``.gif`` names the clip (the other files beside it, same stem);
    anything else is a folder (``default`` when None). Checked writable; nothing is created."""
    if out is not None and Path(out).suffix.lower() in (".mp4", ".gif"):
        out = Path(out)
        check_out(out.parent)
        return out.parent, out.with_name(out.stem)
    folder = Path(out) if out is not None else default
    check_out(folder)
    return folder, None


def numbered_stems(base: Path, names: list[str]) -> list[Path]:
    """One stem per clip: ``base`` itself for one clip, else ``base-<name>`` for each."""
    return [base] if len(names) == 1 else [base.with_name(f"{base.name}-{n}") for n in names]


@dataclass
class Clip:
    paths: list[Path]
    frames: int
    info: dict = field(default_factory=dict)
