"""A tiny continuous task for fast tests: output the observed target.

obs = [target, offset]; action a in [-1, 1]; reward = -(a - target)^2 per step;
20 steps per episode.  ``reset(options={"offset": v})`` sets a task parameter
that is reported in ``info`` (for sweep tests); ``is_success`` is true when the
mean squared error of the episode is below ``success_mse`` (default 0.05).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class ToyTarget(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, episode_steps: int = 20, nan_after: int | None = None, render_mode=None,
                 success_mse: float = 0.05):
        self.observation_space = spaces.Box(-2.0, 2.0, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.episode_steps = episode_steps
        self.nan_after = nan_after
        self.success_mse = success_mse
        self.total_steps = 0

    def _obs(self):
        return np.array([self.target, self.offset], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.offset = float((options or {}).get("offset", 0.0))
        self.target = float(np.clip(self.np_random.uniform(-0.8, 0.8) + self.offset, -1, 1))
        self.t = 0
        self.sq_err = 0.0
        return self._obs(), {"offset": self.offset}

    def step(self, action):
        a = float(np.clip(action, -1, 1)[0])
        err = (a - self.target) ** 2
        self.sq_err += err
        reward = -err
        self.total_steps += 1
        if self.nan_after is not None and self.total_steps > self.nan_after:
            reward = float("nan")
        self.t += 1
        self.target = float(np.clip(self.np_random.uniform(-0.8, 0.8) + self.offset, -1, 1))
        done = self.t >= self.episode_steps
        info = {"offset": self.offset}
        if done:
            info["is_success"] = self.sq_err / self.t < self.success_mse
        return self._obs(), reward, False, done, info


def register() -> None:
    """ToyTarget-v0 and its variants in gymnasium's registry (conftest, and workers of the suite's
    process runner, which start in a fresh interpreter)."""
    if "ToyTarget-v0" not in gym.registry:
        gym.register("ToyTarget-v0", entry_point="toy_env:ToyTarget", max_episode_steps=20)
        gym.register("ToyNaN-v0", entry_point="toy_env:ToyTarget", kwargs={"nan_after": 150},
                     max_episode_steps=20)
        # success when the mean squared error is below 0.2: some episodes succeed, some do not
        gym.register("ToyLoose-v0", entry_point="toy_env:ToyTarget", kwargs={"success_mse": 0.2},
                     max_episode_steps=20)
