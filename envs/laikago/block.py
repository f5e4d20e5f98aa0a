"""Block geometry: resize the block in a compiled model, and the block sensor."""

from __future__ import annotations

import mujoco
import numpy as np

from envs.laikago.spec import BLOCK_HALF_LENGTH_Y, SENSING_RANGE, Task


def apply_block(model: mujoco.MjModel, task: Task) -> None:
    """Resize and place the block geom in ``model`` (no recompilation).

    Height 0 moves the block 10 m below the floor, where nothing can touch it.
    The collision bounds MuJoCo computed at compile time are updated too:
    ``geom_rbound``, ``geom_aabb`` and the block's node in the world body's
    bounding-volume hierarchy (``bvh_aabb``); without the last one the
    mid-phase keeps testing the compile-time box and misses contacts.
    """
    gid = model.geom("block").id
    bid = int(model.geom_bodyid[gid])
    nodes = range(model.body_bvhadr[bid], model.body_bvhadr[bid] + model.body_bvhnum[bid])
    (node,) = [n for n in nodes if model.bvh_nodeid[n] == gid]
    h = float(task.height)
    if h <= 1e-9:
        half = np.array([0.05, 0.05, 0.05])
        pos = np.array([task.near + 0.05, 0.0, -10.0])
        model.geom_rgba[gid, 3] = 0.0
    else:
        half = np.array([task.width / 2, BLOCK_HALF_LENGTH_Y, h / 2])
        pos = np.array([task.near + task.width / 2, 0.0, h / 2])
        model.geom_rgba[gid, 3] = 1.0
    model.geom_size[gid] = half
    model.geom_pos[gid] = pos
    model.geom_rbound[gid] = float(np.linalg.norm(half))
    model.geom_aabb[gid] = np.concatenate([np.zeros(3), half])
    model.bvh_aabb[node] = np.concatenate([pos, half])  # world body frame = world
    # refit the ancestors (children come after their parent in the node array)
    for n in reversed(nodes):
        c0, c1 = model.bvh_child[n]
        if c0 < 0:
            continue
        boxes = [model.bvh_aabb[c] for c in (c0, c1) if c >= 0]
        lo = np.min([b[:3] - b[3:] for b in boxes], axis=0)
        hi = np.max([b[:3] + b[3:] for b in boxes], axis=0)
        model.bvh_aabb[n] = np.concatenate([(lo + hi) / 2, (hi - lo) / 2])


def block_sensor(trunk_x: float, task: Task) -> np.ndarray:
    """Paper 000's block sensor: [visible, height, width, distance].

    ``distance`` = block near face minus trunk x. The block is sensed while
    it is at most SENSING_RANGE ahead and the trunk has not passed its far
    face; otherwise the sensor reads all zeros (visible flag 0).
    """
    d = task.near - trunk_x
    if d <= SENSING_RANGE and trunk_x <= task.far:
        return np.array([1.0, task.height, task.width, d])
    return np.zeros(4)
