"""Videos: test episodes of a run's final model, CTO reference trajectories, clips in the report.

* :func:`record_run` plays deterministic test episodes exactly as ``bench evaluate`` does
  (:func:`bench.evaluate.run_episodes` on :func:`bench.evaluate.load_run`'s model, its
  VecNormalize statistics and the algorithm's env wrapper); a :class:`FrameRecorder`
  wrapper around that env grabs one frame after the reset and one after every step, so an
  episode of length L gives L + 1 frames.
* :func:`record_buffer` replays CTO reference trajectories with :meth:`Buffer.replay`
  through the same wrapper (one clip per stage, or a 3 x 3 grid of all stages).
* :func:`bench.report.videos.add_report_videos` puts one clip per env and algorithm into
  ``bench report`` (it lives with the report: recording knows nothing of reports).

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

Modules: :mod:`~bench.record.gl` (headless backends), :mod:`~bench.record.frames` (cameras, frame
sources, :class:`FrameRecorder`), :mod:`~bench.record.captions`, :mod:`~bench.record.clips`
(encoding, ``--out`` naming), :mod:`~bench.record.run` and :mod:`~bench.record.buffer`; the names
below are re-exported here, where they were before the split.
"""

from __future__ import annotations

from bench.record.captions import caption, tile, word_gap  # noqa: F401
from bench.record.clips import (GIF_FPS, GIF_WIDTH, Clip, ClipWriter, check_out, gif_frame_ms, gif_step,  # noqa: F401
                                numbered_stems, out_target, sweep_stale_temps, with_ext)
from bench.record.frames import (BLOCK_VISUAL_HALF_Y, SIZE, EnvFrames, FrameRecorder, MujocoFrames,  # noqa: F401
                                 frame_source, laikago_camera, render_mode_for)
from bench.record.gl import GL_BACKENDS, choose_mujoco_gl, prepare_headless  # noqa: F401
from bench.record.buffer import record_buffer  # noqa: F401
from bench.record.run import _out_stems, clip_name, parse_sets, record_run  # noqa: F401
