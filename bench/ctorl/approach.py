"""imitation v2's approach option ``approach: stop``: arrive the way the reference starts, then jump.

The CTO references start *standing* at a spot ``x_0`` (reference frame 0's trunk x relative to the
block's near face, about -0.3 m), and from there they are trackable (8/9 robust v2 stages >= 80 % from
perturbed standing starts). A policy that runs to the block arrives at 2.6 m/s, and the default
hand-over (``approach: run``: the clock starts as the trunk crosses ``x_0 - start_tol``) gives it a
standing reference it cannot follow (issue 28's recipe pilot). With ``approach: stop`` the robot is
asked to stop at ``x_0`` first:

* **Approach reward** (bounded in [0, 1], paid in place of ``r_imi`` while the clock waits):
  ``r_app = g(d) ((1 - h(d)) + h(d) s(dv) p)`` with ``d`` = trunk x - block - ``x_0`` (signed, m),
  ``g = exp(-|d| / stop_scale)`` (forward distance to the spot), ``h = exp(-(d / stop_near)^2)``
  (nearness: the speed and pose kernels only count near the spot, so running far away is not
  penalised), ``s = exp(-(dv / stop_speed)^2)`` with ``dv`` the planar trunk speed error against
  frame 0's (about 0 m/s), and ``p`` frame 0's pose kernel (v2's calibrated joint-angle kernel). It is
  1 exactly at the spot, at rest, in frame 0's pose.
  With ``stop_shape: bonus`` it is ``r_app = g(d) (1 + h(d) s(dv) p) / 2`` instead: with the gate above, a
  robot near the spot that is not yet at rest in frame 0's pose earns less than one standing 0.7 m short
  of it (the residual-scale approach pilot's policy stopped there, or walked away), while the bonus shape
  grows toward the spot for any speed and pose and pays the at-rest, in-pose half on top.
* **Hand-over** only at the spot at rest: ``|d| < stop_tol``, ``dv < stop_speed`` and the trunk within
  v2's early-termination bounds of the hand-over frame (the nearest phase in the window, as
  ``approach: run``).
* **Passed the spot** (training only, like v2's early termination): an episode whose trunk gets more
  than ``stop_tol`` past ``x_0`` without a hand-over is terminated (``info["passed_start"]``): it ran
  into the block instead of stopping.

Written by hand: a few kernels on the wrapper's own state (no library shapes an approach to a
reference start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

APPROACHES = ("run", "stop")  # the ``approach`` hyperparameter's values; run = the behaviour before it
SHAPES = ("gate", "bonus")  # the ``stop_shape`` hyperparameter's values; gate = the reward above


@dataclass(frozen=True)
class StopParams:
    tol: float = 0.1    # m: hand-over distance to the spot, and how far past it the episode ends
    speed: float = 0.3  # m/s: hand-over speed error, and the speed kernel's scale
    scale: float = 1.0  # m: the distance kernel's length
    near: float = 0.5   # m: where the speed and pose kernels come in
    shape: str = "gate"  # gate: the module docstring's r_app; bonus: g (1 + h s p) / 2, see approach_reward


def approach_reward(d: float, dv: float, pose_kernel: float, p: StopParams) -> float:
    """``r_app`` of the module docstring: ``d`` signed distance past the spot (m), ``dv`` speed error (m/s)."""
    g = math.exp(-abs(d) / p.scale)
    h = math.exp(-((d / p.near) ** 2))
    s = math.exp(-((dv / p.speed) ** 2))
    if p.shape == "bonus":  # never lower nearer the spot: the speed and pose kernels only add a bonus there
        return 0.5 * g * (1.0 + h * s * pose_kernel)
    return g * ((1.0 - h) + h * s * pose_kernel)


def at_spot(d: float, dv: float, p: StopParams) -> bool:
    """Position and speed conditions of the hand-over (the trunk-pose bound is the wrapper's ET test)."""
    return abs(d) < p.tol and dv < p.speed


def passed_spot(d: float, p: StopParams) -> bool:
    return d > p.tol
