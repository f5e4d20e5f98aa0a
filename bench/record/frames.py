"""Frames of an env: our own :class:`mujoco.Renderer` on a MuJoCo env's model and data (shadows,
reflections and multisampling off; the Laikago side camera, the Gymnasium envs' default camera),
``env.render()`` for the others, and :class:`FrameRecorder`, the wrapper that draws one frame
after every reset and step."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np

from bench.errors import UserError
from bench.record.gl import INSTALL

SIZE = (320, 240)  # width, height of a clip
#: the Laikago block spans the lane (+-5 m) in the physics; drawn +-0.6 m so that a side camera is not inside it
BLOCK_VISUAL_HALF_Y = 0.6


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
                            f"or osmesa before Python starts, after `{INSTALL['egl']}` or "
                            f"`{INSTALL['osmesa']}`") from None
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
