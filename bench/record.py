"""Videos: test episodes of a run's final model, CTO reference trajectories, clips in the report.

* :func:`record_run` plays deterministic test episodes exactly as ``bench evaluate`` does
  (:func:`bench.evaluate.run_episodes` on :func:`bench.evaluate.load_run`'s model, its
  VecNormalize statistics and the algorithm's env wrapper); a :class:`FrameRecorder`
  wrapper around that env grabs one frame after the reset and one after every step, so an
  episode of length L gives L + 1 frames.
* :func:`record_buffer` replays CTO reference trajectories with :meth:`Buffer.replay`
  through the same wrapper (one clip per stage, or a 3 x 3 grid of all stages).
* :func:`add_report_videos` puts one clip per env and algorithm into ``bench report``.

Frames: MuJoCo envs are drawn by our own :class:`mujoco.Renderer` on the env's model and
data, with shadows, reflections and multisampling off (on the software rasteriser, Mesa's
llvmpipe, a shadow pass costs about five times the rest of the frame, and 4x multisampling
2.5x) and a camera chosen by the registry family: the env's own default camera for the Gymnasium MuJoCo envs, a side camera that follows the trunk for the
Laikago tasks (:func:`laikago_camera`). Other envs (Box2D) use ``env.render()`` with
pygame's offscreen surface. MP4 is written with imageio's ffmpeg plugin (the ffmpeg binary
ships in the ``imageio-ffmpeg`` wheel), GIF with Pillow. Captions are burned into the frames
with Pillow; a JSON file beside each clip holds the episode's numbers.

Written by hand (no library does it): the headless backend probe, the caption strip, the
frame grid and the clip naming.
"""

from __future__ import annotations

import functools
import math
import os
import re
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import gymnasium as gym
import numpy as np

from bench.errors import UserError
from bench.paths import resolve_recorded, shown_path

SIZE = (320, 240)  # width, height of a clip
GIF_WIDTH = 240  # the GIF is a smaller copy at about GIF_FPS
GIF_FPS = 12.5
GL_BACKENDS = ("egl", "osmesa")
#: the Laikago block spans the lane (+-5 m) in the physics; drawn +-0.6 m so that a side camera is not inside it
BLOCK_VISUAL_HALF_Y = 0.6
_INSTALL = {"egl": "apt-get install libegl1 libgl1-mesa-dri", "osmesa": "apt-get install libosmesa6"}
#: a context alone is not enough (GLFW without a display only warns): draw one frame
_PROBE = ("import mujoco; r = mujoco.Renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 16, 16); "
          "r.render(); print('GL-OK', flush=True)")


# ------------------------------------------------------------------------ headless backends
def _probe_backend(name: str) -> str | None:
    """None if MuJoCo can open an offscreen context with MUJOCO_GL=name (in a subprocess), else why."""
    env = dict(os.environ, MUJOCO_GL=name, PYOPENGL_PLATFORM=name)
    try:
        p = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        return "timed out"
    if "GL-OK" in p.stdout:
        return None
    lines = [ln for ln in (p.stderr or p.stdout).strip().splitlines() if ln.strip()]
    return lines[-1][:160] if lines else f"exit status {p.returncode}"


def choose_mujoco_gl(probe: Callable[[str], str | None] = _probe_backend) -> str:
    """Pick a headless OpenGL backend for MuJoCo and export it (MUJOCO_GL, PYOPENGL_PLATFORM).

    MuJoCo reads MUJOCO_GL once, when it is imported: a value already set is kept (and
    checked), otherwise EGL then OSMesa are tried, each in a subprocess. Raises UserError
    saying what to install when none works, or when MuJoCo was imported before a backend
    was chosen.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if "mujoco" in sys.modules:
        import mujoco

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # GLFW's warnings: the exception below says it
                mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16).close()
        except Exception as exc:  # noqa: BLE001 - any failure means: no usable context in this process
            raise UserError(f"MuJoCo cannot render in this process (MUJOCO_GL={chosen or 'unset'}: "
                            f"{type(exc).__name__}: {str(exc)[:120]}); set MUJOCO_GL=egl (or osmesa) before "
                            f"Python starts, after `{_INSTALL['egl']}` or `{_INSTALL['osmesa']}`") from None
        return chosen or "glfw"
    candidates = (chosen,) if chosen else GL_BACKENDS
    errors = {}
    for name in candidates:
        why = probe(name)
        if why is None:
            os.environ["MUJOCO_GL"] = name
            if name in GL_BACKENDS:
                os.environ.setdefault("PYOPENGL_PLATFORM", name)
            return name
        errors[name] = why
    tried = "; ".join(f"{k}: {v}" for k, v in errors.items())
    hint = (f"install EGL (`{_INSTALL['egl']}`) or OSMesa (`{_INSTALL['osmesa']}`) and unset MUJOCO_GL"
            if not chosen else f"unset MUJOCO_GL to try {' then '.join(GL_BACKENDS)}"
                               + (f", or `{_INSTALL[chosen]}`" if chosen in _INSTALL else ""))
    raise UserError(f"no headless OpenGL backend for MuJoCo rendering ({tried}); {hint}")


def prepare_headless(family: str) -> str:
    """Set up offscreen rendering for an env family; returns the backend's name."""
    if family in ("mujoco", "laikago"):
        return choose_mujoco_gl()
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # pygame's offscreen surface (Box2D, classic control)
    try:
        import pygame  # noqa: F401
    except ImportError:
        raise UserError("rendering this env needs pygame; pip install 'gymnasium[box2d]' (it brings pygame)") \
            from None
    return "pygame (SDL_VIDEODRIVER=" + os.environ["SDL_VIDEODRIVER"] + ")"


# ----------------------------------------------------------------------------- cameras
def laikago_camera(cam, data, trunk_id: int) -> None:
    """Side view that follows the trunk: looks 0.5 m ahead of it at a fixed 0.35 m height from
    3 m to its right, so a 0-0.4 m block ahead stays in view through the approach and the jump
    (the block is drawn BLOCK_VISUAL_HALF_Y wide, see :class:`MujocoFrames`)."""
    import mujoco

    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (float(data.xpos[trunk_id][0]) + 0.5, 0.0, 0.35)
    cam.distance = 3.0
    cam.azimuth = 90.0  # from -y towards +y: +x (forward) to the right
    cam.elevation = -12.0


def _default_camera(cam, config: dict | None) -> None:
    """The env's own default camera (Gymnasium's default_camera_config), tracking when it names a body."""
    import mujoco

    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    for key, value in (config or {}).items():
        if isinstance(value, np.ndarray) or isinstance(value, (list, tuple)):
            getattr(cam, key)[:] = value
        else:
            setattr(cam, key, value)
    if (config or {}).get("trackbodyid", -1) >= 0:
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING


class MujocoFrames:
    """Offscreen frames of a MuJoCo env's model and data (shadows and reflections off)."""

    def __init__(self, env, family: str, size: tuple[int, int] = SIZE):
        import mujoco

        self.base = env.unwrapped
        model = self.base.model
        w, h = size
        model.vis.quality.offsamples = 0  # no multisampling: 2.5x faster on the software rasteriser (visual only)
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), w)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), h)
        try:
            self.renderer = mujoco.Renderer(model, height=h, width=w)
        except Exception as exc:  # noqa: BLE001 - e.g. mujoco.FatalError: no OpenGL context
            gl = os.environ.get("MUJOCO_GL") or "unset"
            raise UserError(f"MuJoCo cannot render offscreen (MUJOCO_GL={gl}: {str(exc)[:100]}); set MUJOCO_GL=egl "
                            f"or osmesa before Python starts, after `{_INSTALL['egl']}` or "
                            f"`{_INSTALL['osmesa']}`") from None
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            self.renderer.scene.flags[flag] = 0
        self.cam = mujoco.MjvCamera()
        self._trim = None
        if family == "laikago":
            trunk = model.body("trunk").id
            self._place = lambda: laikago_camera(self.cam, self.base.data, trunk)
            self._trim = model.geom("block").id
        else:
            renderer = getattr(self.base, "mujoco_renderer", None)
            _default_camera(self.cam, getattr(renderer, "default_cam_config", None))
            self._place = lambda: None

    def __call__(self) -> np.ndarray:
        import mujoco

        self._place()
        self.renderer.update_scene(self.base.data, camera=self.cam)
        if self._trim is not None:  # draw the lane-wide block BLOCK_VISUAL_HALF_Y wide so the side camera sees past it
            scn = self.renderer.scene
            for g in scn.geoms[:scn.ngeom]:
                if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid == self._trim:
                    g.size[1] = min(g.size[1], BLOCK_VISUAL_HALF_Y)
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


class EnvFrames:
    """``env.render()`` (the env was made with render_mode='rgb_array'), fitted into ``size``
    with its aspect ratio kept (black bars)."""

    def __init__(self, env, size: tuple[int, int] = SIZE):
        self.env, self.size = env, size

    def __call__(self) -> np.ndarray:
        frame = np.asarray(self.env.render())
        if frame.shape[1::-1] != tuple(self.size):
            from PIL import Image, ImageOps

            frame = np.asarray(ImageOps.pad(Image.fromarray(frame), self.size, Image.BILINEAR, color=(0, 0, 0)))
        return frame

    def close(self) -> None:
        pass


def frame_source(env, family: str, size: tuple[int, int] = SIZE):
    return MujocoFrames(env, family, size) if family in ("mujoco", "laikago") else EnvFrames(env, size)


def render_mode_for(family: str) -> str | None:
    """MuJoCo envs are drawn by :class:`MujocoFrames` (no env render mode); others by env.render()."""
    return None if family in ("mujoco", "laikago") else "rgb_array"


# ----------------------------------------------------------------------------- captions
@functools.lru_cache(maxsize=8)
def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def word_gap(size: int) -> float:
    """Pixels between two words of a caption in a font of ``size`` px: Pillow's default font
    (Aileron) has a space of 2 px at 10 px, narrower than some gaps between letters, so words
    ran together ("firstatstep52"); 0.6 of the font size reads as a space at every size."""
    return max(float(_font(size).getlength(" ")), 0.6 * size)


def caption(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` with ``lines`` written in white on a dark strip across its top; each space of a
    line is :func:`word_gap` wide (words are drawn one by one)."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(frame)
    size = max(9, frame.shape[0] // 22)
    font, gap = _font(size), word_gap(size)
    strip = int(len(lines) * (size + 3) + 4)
    draw = ImageDraw.Draw(img, "RGBA")
    draw.rectangle([0, 0, img.width, strip], fill=(0, 0, 0, 150))
    for k, text in enumerate(lines):
        x, y = 4.0, 2 + k * (size + 3)
        for word in text.split(" "):  # "a  b" keeps its two spaces
            if word:
                draw.text((round(x), y), word, fill=(255, 255, 255, 255), font=font)
                x += font.getlength(word)
            x += gap
    return np.asarray(img)


def tile(frames: list[np.ndarray], cols: int) -> np.ndarray:
    """Frames of one size side by side, ``cols`` per row (missing tiles black)."""
    h, w, c = frames[0].shape
    rows = math.ceil(len(frames) / cols)
    out = np.zeros((rows * h, cols * w, c), dtype=np.uint8)
    for k, f in enumerate(frames):
        r, q = divmod(k, cols)
        out[r * h:(r + 1) * h, q * w:(q + 1) * w] = f
    return out


# ------------------------------------------------------------------------------- clips
def _with(stem: Path, ext: str) -> Path:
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

        self.mp4, self.gif = _with(stem, ".mp4"), (_with(stem, ".gif") if gif else None)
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


# --------------------------------------------------------------------------- recording
class FrameRecorder(gym.Wrapper):
    """After every reset and step, draws a frame and hands it with the step's numbers to
    ``sink(episode, t, ret, info, frame)`` (``episode`` counts resets, ``ret`` is the return so far)."""

    def __init__(self, env, frames, sink):
        super().__init__(env)
        self.frames, self.sink = frames, sink
        self.episode, self.t, self.ret = -1, 0, 0.0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.episode, self.t, self.ret = self.episode + 1, 0, 0.0
        self.sink(self.episode, 0, 0.0, info, self.frames())
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.t += 1
        self.ret += float(reward)
        self.sink(self.episode, self.t, self.ret, info, self.frames())
        return obs, reward, terminated, truncated, info


def parse_sets(items: list[str] | None, entry) -> dict[str, float]:
    """``["height=0.4"]`` -> {"height": 0.4}, checked against the env's task parameters and ranges."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not entry.task_params:
            raise UserError(f"--set {item}: {entry.id} has no task parameters; drop --set")
        if not sep or name not in entry.task_params:
            raise UserError(f"--set {item}: not a task parameter of {entry.id}; use one of "
                            f"{', '.join(f'{k}=V' for k in entry.task_params)}")
        lo, hi = entry.task_params[name]
        try:
            v = float(value)
        except ValueError:
            raise UserError(f"--set {item}: '{value}' is not a number; e.g. --set {name}={hi}") from None
        if not (lo <= v <= hi):
            raise UserError(f"--set {item}: {name} must be in [{lo}, {hi}]")
        out[name] = v
    return out


def clip_name(seed: int, sets: dict[str, float] | None = None) -> str:
    """File stem of the clip of the test episode reset with ``seed`` (what the report looks for)."""
    return f"episode-seed{seed}" + "".join(f"-{k}{v:g}" for k, v in (sets or {}).items())


def check_out(folder: Path) -> None:
    """UserError unless ``folder`` exists as a writable folder or could be made (creates nothing:
    the folder is made only once rendering works, so a failed command leaves no empty folder)."""
    p = Path(folder).absolute()
    while not p.exists():
        p = p.parent
    if not p.is_dir() or not os.access(p, os.W_OK | os.X_OK):
        raise UserError(f"cannot write to output folder '{folder}' ({p} is not a writable folder); "
                        f"choose a writable --out")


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


def _numbered(base: Path, names: list[str]) -> list[Path]:
    """One stem per clip: ``base`` itself for one clip, else ``base-<name>`` for each."""
    return [base] if len(names) == 1 else [base.with_name(f"{base.name}-{n}") for n in names]


def _out_stems(out: Path | None, run_dir: Path, seed: int, episodes: int, sets: dict[str, float]) -> list[Path]:
    """One file stem per episode: ``--out`` a folder (default ``<run>/videos``) or a ``.mp4``/``.gif`` file."""
    folder, base = out_target(out, run_dir / "videos")
    if base is not None:
        return _numbered(base, [f"ep{i}" for i in range(episodes)])
    return [folder / clip_name(seed + i, sets) for i in range(episodes)]


@dataclass
class Clip:
    paths: list[Path]
    frames: int
    info: dict = field(default_factory=dict)


def record_run(run_dir, episodes: int = 1, seed: int | None = None, out=None, sets: list[str] | None = None,
               size: tuple[int, int] = SIZE, gif: bool = True) -> list[Clip]:
    """Record ``episodes`` deterministic test episodes of a run's final model (reset seeds seed + i,
    default bench evaluate's 1000000 + i), exactly as bench evaluate plays them."""
    from bench.evaluate import TEST_SEED_BASE, load_run, read_manifest, run_episodes
    from bench.io import atomic_write_json, ensure_writable_dir
    from bench.registry import get_algo, get_env

    run_dir = Path(run_dir)
    if episodes <= 0:
        raise UserError(f"--episodes must be positive, got {episodes}")
    seed = TEST_SEED_BASE if seed is None else int(seed)
    if seed < 0:
        raise UserError(f"--seed must be >= 0 (a reset seed; episode i uses seed + i), got {seed}")
    if not (run_dir / "manifest.json").is_file():
        raise UserError(f"--run '{run_dir}' is not a run folder (no manifest.json); pass a folder "
                        f"<env>/<algo>/seed<k>/ written by bench train")
    # cheap checks first, then the GL backend (before anything imports MuJoCo), then the model
    try:
        manifest = read_manifest(run_dir)
        if not (run_dir / "model.zip").is_file():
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
        atomic_write_json(_with(stems[i], ".json"), info)
        clips.append(Clip(paths + [_with(stems[i], ".json")], writers[i].n, info))
    return clips


# ------------------------------------------------------------------------- CTO buffers
def record_buffer(buffer_dir, stage: int | None = None, grid: bool = False, out=None,
                  size: tuple[int, int] = SIZE, gif: bool = True) -> list[Clip]:
    """Replay CTO reference trajectories (:meth:`Buffer.replay`) to clips: one per stage (all
    stages, or ``stage``), or one 3 x 3 grid of all stages (``grid``). Default ``--out``:
    ``<buffer folder>/videos``."""
    from bench.cto.buffer import load_buffer
    from bench.io import atomic_write_json, ensure_writable_dir
    from bench.registry import get_env

    buffer_dir = Path(buffer_dir)
    if not buffer_dir.exists():
        raise UserError(f"--buffer '{buffer_dir}' does not exist; pass the folder with buffer.npz and buffer.json "
                        f"(e.g. results/cto/hurdle/curricular)")
    buf = load_buffer(buffer_dir)
    n = len(buf)
    if stage is not None and not (0 <= stage < n):
        raise UserError(f"--stage {stage}: unknown stage; this buffer has stages 0-{n - 1} "
                        f"(heights {', '.join(f'{h:g}' for h in buf.heights)} m)")
    folder, base = out_target(out, (buffer_dir if buffer_dir.is_dir() else buffer_dir.parent) / "videos")
    entry = get_env(buf.env_id)
    backend = prepare_headless(entry.family)
    ensure_writable_dir(folder)
    stages = list(range(n)) if stage is None else [stage]
    names = [f"{buf.task}-stage{k}-height{buf.heights[k]:g}" for k in stages]
    stems = [folder / name for name in names] if base is None else _numbered(base, [f"stage{k}" for k in stages])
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
        atomic_write_json(_with(stem, ".json"), info)
        return [Clip(paths + [_with(stem, ".json")], w.n, info)]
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
        atomic_write_json(_with(stem, ".json"), info)
        clips.append(Clip(paths + [_with(stem, ".json")], w.n, info))
    return clips


# ----------------------------------------------------------------------------- report
def median_seed_runs(runs, scores) -> list[dict]:
    """Per env and algorithm, the run whose score is the median across seeds (the lower middle
    one for an even count): dicts env, algo, seed, run_dir, score."""
    import pandas as pd

    if runs is None or not len(runs) or scores is None or not len(scores):
        return []
    df = runs[["env", "algo", "seed", "run_dir"]].merge(scores[["env", "algo", "seed", "score"]],
                                                        on=["env", "algo", "seed"], how="inner")
    picks = []
    for (env, algo), g in df.groupby(["env", "algo"], sort=True):
        g = g.sort_values(["score", "seed"], kind="stable").reset_index(drop=True)
        row = g.iloc[(len(g) - 1) // 2]
        picks.append({"env": env, "algo": algo, "seed": int(row["seed"]), "run_dir": str(row["run_dir"]),
                      "score": float(row["score"]) if pd.notna(row["score"]) else float("nan")})
    return picks


def report_video_blocks(rep, out_dir, record: bool = False) -> list:
    """Blocks of the report's "Videos" section: per env, one clip per algorithm (the median-score
    seed's first test episode). Clips already in ``<run>/videos/`` are copied into
    ``<out>/videos/``; with ``record`` the missing ones are recorded there. Returns
    [("h2", ...), ("p", ...), ("raw", markdown, html), ...] (empty when there is nothing to show)."""
    import base64
    import html
    import shutil

    from bench.evaluate import TEST_SEED_BASE

    picks = median_seed_runs(rep.tables.get("runs"), rep.tables.get("scores"))
    out_dir = Path(out_dir)
    name = clip_name(TEST_SEED_BASE)
    shown, missing = [], []
    for p in picks:
        run_dir = resolve_recorded(p["run_dir"], rep.runs_dir)
        src = run_dir / "videos" / name
        dest = out_dir / "videos" / p["env"] / f"{p['algo']}-seed{p['seed']}"
        if not _with(src, ".mp4").is_file() and record:
            record_run(run_dir, episodes=1, out=_with(dest, ".mp4"))
        elif _with(src, ".mp4").is_file():
            dest.parent.mkdir(parents=True, exist_ok=True)
            for ext in (".mp4", ".gif", ".json"):
                if _with(src, ext).is_file():
                    shutil.copyfile(_with(src, ext), _with(dest, ext))
        if _with(dest, ".mp4").is_file():
            shown.append((p, dest))
        else:
            missing.append(p)
    if not shown:
        return []
    blocks = [("h2", "Videos"),
              ("p", f"Per environment, one clip per algorithm: the first test episode (reset seed {TEST_SEED_BASE}) "
                    "of the seed with the median score, deterministic policy, as `bench evaluate` plays it "
                    "(`bench record`). GIF here (reduced size and frame rate), MP4 beside it in `videos/`.")]
    for env in sorted({p["env"] for p, _ in shown}):
        md, hx = [f"### {env}", ""], [f"<h3>{html.escape(env)}</h3><div style='display:flex;flex-wrap:wrap;gap:8px'>"]
        for p, dest in [(p, d) for p, d in shown if p["env"] == env]:
            rel = dest.relative_to(out_dir).as_posix()
            label = f"{p['algo']} (seed {p['seed']}, score {p['score']:.1f})"
            gif_file = _with(dest, ".gif")
            if gif_file.is_file():
                md.append(f"[![{label}]({rel}.gif)]({rel}.mp4) ")
                data = base64.b64encode(gif_file.read_bytes()).decode()
                hx.append(f"<figure style='margin:0'><img alt='{html.escape(label)}' src='data:image/gif;base64,{data}'>"
                          f"<figcaption>{html.escape(label)} <a href='{html.escape(rel)}.mp4'>MP4</a></figcaption>"
                          "</figure>")
            else:
                md.append(f"[{label}]({rel}.mp4) ")
                hx.append(f"<p><a href='{html.escape(rel)}.mp4'>{html.escape(label)}</a></p>")
        hx.append("</div>")
        blocks.append(("raw", "\n".join(md), "\n".join(hx)))
    if missing:
        blocks.append(("ul", [f"no clip for {p['env']} {p['algo']} (seed {p['seed']}): run `bench report --videos` "
                              f"or `bench record --run {shown_path(resolve_recorded(p['run_dir'], rep.runs_dir))}`" for p in missing]))
    return blocks


def add_report_videos(rep, out_dir, record: bool = False) -> None:
    """Insert the Videos section into ``rep.blocks`` before its "Files" section."""
    blocks = report_video_blocks(rep, out_dir, record=record)
    if not blocks:
        return
    at = next((i for i, b in enumerate(rep.blocks) if b[0] == "h2" and b[1] == "Files"), len(rep.blocks))
    rep.blocks[at:at] = blocks
