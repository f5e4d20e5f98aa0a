"""Fixtures: synthetic run folders that follow CONTRIBUTING.md exactly, in tmp_path only."""

from __future__ import annotations

import pytest

from bench.report.synthetic import make_episodes, make_suite

ENVS = {"Hopper-v5": (16.67, 3606.0), "Walker2d-v5": (1.77, 4718.0), "BipedalWalker-v3": (-102.82, 306.0)}
ALGOS = {"PPO": 0.6, "SAC": 0.9, "A2C": 0.3}
SEEDS = range(5)


def make_test_suite(root):
    """3 envs x 3 algos x 5 seeds of complete runs (8 evaluations x 3 episodes) under ``root``."""
    make_suite(root, ENVS, ALGOS, SEEDS, n_evals=8, eval_freq=1000, episodes_per_eval=3, noise=0.1)
    return root


def make_test_episodes(path):
    """An episodes.csv like `bench evaluate --sweep height=0:0.4:0.05` writes, two Laikago tasks."""
    df = make_episodes(path, ["LaikagoJumpUp-v0", "LaikagoHurdle-v0"], {"PPO": 0.5, "CTO-RL": 1.0}, range(3),
                       episodes_per_value=4)
    return path, df


@pytest.fixture
def suite(tmp_path):
    """tmp_path/results: see make_test_suite."""
    return make_test_suite(tmp_path / "results")


@pytest.fixture
def episodes_csv(tmp_path):
    """tmp_path/reports/episodes.csv (found by default from tmp_path/results): see make_test_episodes."""
    return make_test_episodes(tmp_path / "reports" / "episodes.csv")
