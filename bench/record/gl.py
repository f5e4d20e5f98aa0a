"""Headless OpenGL for MuJoCo and pygame: probe EGL then OSMesa in a subprocess and export the one
that draws (:func:`choose_mujoco_gl`), or say what to install.  Written by hand: no library probes
MuJoCo's backends."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from typing import Callable

from bench.errors import UserError

GL_BACKENDS = ("egl", "osmesa")
#: what to install for each headless backend (named in the errors)
INSTALL = {"egl": "apt-get install libegl1 libgl1-mesa-dri", "osmesa": "apt-get install libosmesa6"}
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
                            f"Python starts, after `{INSTALL['egl']}` or `{INSTALL['osmesa']}`") from None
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
    hint = (f"install EGL (`{INSTALL['egl']}`) or OSMesa (`{INSTALL['osmesa']}`) and unset MUJOCO_GL"
            if not chosen else f"unset MUJOCO_GL to try {' then '.join(GL_BACKENDS)}"
                               + (f", or `{INSTALL[chosen]}`" if chosen in INSTALL else ""))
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
