"""Helpers shared by the report tests."""

from __future__ import annotations

import numpy as np

from bench.report.synthetic import write_run


def break_runs(root):
    """Damage runs of `suite` in every way the loader must report; returns {run_dir: expected substring}."""
    expected = {}
    d = root / "Hopper-v5" / "PPO" / "seed1"
    (d / "manifest.json").write_text("{not json")
    expected["Hopper-v5/PPO/seed1"] = "unreadable manifest.json"
    d = root / "Hopper-v5" / "SAC" / "seed2"
    (d / "eval.csv").write_text("")
    expected["Hopper-v5/SAC/seed2"] = "empty eval.csv"
    d = root / "Walker2d-v5" / "A2C" / "seed3"
    write_run(root, "Walker2d-v5", "A2C", 3, [1000, 2000], np.ones((2, 3)), status="running", timesteps=8000)
    expected["Walker2d-v5/A2C/seed3"] = "status 'running' at 2000/8000 steps"
    d = root / "Walker2d-v5" / "SAC" / "seed4"
    (d / "eval.csv").unlink()
    expected["Walker2d-v5/SAC/seed4"] = "no eval.csv"
    d = root / "BipedalWalker-v3" / "PPO" / "seed0"
    (d / "manifest.json").unlink()
    expected["BipedalWalker-v3/PPO/seed0"] = "no manifest.json"
    d = root / "BipedalWalker-v3" / "A2C" / "seed1"
    (d / "eval.csv").write_text("timesteps,episode,return,length\n")
    expected["BipedalWalker-v3/A2C/seed1"] = "empty eval.csv (header only"
    return expected
