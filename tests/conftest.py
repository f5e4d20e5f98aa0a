import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


def pytest_configure(config):
    import gymnasium as gym

    if "ToyTarget-v0" not in gym.registry:
        gym.register("ToyTarget-v0", entry_point="toy_env:ToyTarget", max_episode_steps=20)
        gym.register("ToyNaN-v0", entry_point="toy_env:ToyTarget", kwargs={"nan_after": 150},
                     max_episode_steps=20)
        # success when the mean squared error is below 0.2: some episodes succeed, some do not
        gym.register("ToyLoose-v0", entry_point="toy_env:ToyTarget", kwargs={"success_mse": 0.2},
                     max_episode_steps=20)


@pytest.fixture(autouse=True)
def _one_torch_thread():
    import torch

    torch.set_num_threads(1)
    yield
