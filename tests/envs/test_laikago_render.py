"""Headless rgb_array rendering (MuJoCo offscreen through EGL or OSMesa).

Runs in a subprocess per backend because MUJOCO_GL must be set before MuJoCo
and PyOpenGL are imported. Skips only when no backend works on this machine
(see envs/README.md for the packages).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = r"""
import json, sys
import numpy as np
import gymnasium as gym
import mujoco
import envs
out = {}
for env_id in envs.ENV_IDS:
    env = gym.make(env_id, render_mode="rgb_array", reset_noise_scale=0.0)
    env.reset(seed=0, options={"height": 0.3, "x": 8.0})  # block far ahead, out of frame
    b = env.unwrapped
    img0 = env.render()
    cam = b.model.camera("track").id
    off0 = b.data.cam_xpos[cam][0] - b.data.subtree_com[1][0]
    b.data.qpos[0] += 4.0  # move the robot 4 m forward: the camera must follow
    mujoco.mj_forward(b.model, b.data)
    env.step(np.zeros(12))
    img1 = env.render()
    off1 = b.data.cam_xpos[cam][0] - b.data.subtree_com[1][0]
    centre = lambda im: im[120:300, 160:320].astype(float)
    out[env_id] = {
        "shape": list(img0.shape), "dtype": str(img0.dtype), "std0": float(img0.std()),
        "std1": float(img1.std()), "cam_offset": [float(off0), float(off1)],
        "centre_diff": float(np.abs(centre(img0) - centre(img1)).mean()),
    }
    env.close()
print("RESULT" + json.dumps(out))
"""


def _run(backend: str):
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    p = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, env=env, capture_output=True, text=True, timeout=180)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT"):
            return json.loads(line[6:]), ""
    return None, (p.stderr or p.stdout)[-400:]


def test_rgb_array_headless_with_tracking_camera():
    errors = {}
    for backend in ("egl", "osmesa"):
        res, err = _run(backend)
        if res is not None:
            break
        errors[backend] = err
    else:
        pytest.skip(f"no headless GL backend works here (install libegl1 or libosmesa6): {errors}")
    for env_id, r in res.items():
        assert r["shape"] == [360, 480, 3] and r["dtype"] == "uint8"
        assert r["std0"] > 5 and r["std1"] > 5  # not a blank frame
        off0, off1 = r["cam_offset"]
        assert abs(off0 - off1) < 0.05, "camera does not follow the robot"
        assert r["centre_diff"] < 40  # the robot is still in the middle of the frame
