"""The committed real runs (results/cto/<task>/): buffers replay to their stored success."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bench.cto.buffer import load_buffer

ROOT = Path(__file__).resolve().parents[2] / "results" / "cto"


@pytest.mark.parametrize("task", ["hurdle", "jump_up"])
@pytest.mark.parametrize("run", ["curricular", "vanilla"])
def test_committed_buffer_replays(task, run):
    buf = load_buffer(ROOT / task / run, task=task)
    assert buf.recorded_mujoco == "4.0.1"  # from the run manifest beside it (the buffers predate the key)
    assert len(buf) == (9 if run == "curricular" else 1)
    assert np.isclose(buf.heights[-1], 0.4)
    env = buf.make_env()
    for k in range(len(buf)):
        rep = buf.replay(k, env=env)
        assert rep["states_match"], (task, run, k, rep["max_state_error"], buf.version_note())
        assert rep["is_success"] == bool(buf.arrays["is_success"][k]), (task, run, k)
    env.close()


@pytest.mark.parametrize("task", ["hurdle", "jump_up"])
def test_committed_comparison_matches_buffers(task):
    df = pd.read_csv(ROOT / task / "comparison.csv")
    cur = load_buffer(ROOT / task / "curricular", task=task)
    van = load_buffer(ROOT / task / "vanilla", task=task)
    assert np.allclose(df.height, cur.heights)
    assert list(df.curricular_success) == [bool(s) for s in cur.arrays["is_success"]]
    assert np.allclose(df.curricular_objective, cur.arrays["objective"], atol=1e-3)
    assert bool(df.vanilla_success.iloc[-1]) == bool(van.arrays["is_success"][0])
    assert np.isclose(df.vanilla_objective.iloc[-1], van.arrays["objective"][0], atol=1e-3)
    # same total number of evaluations
    assert df.curricular_cumulative_evaluations.iloc[-1] == df.vanilla_evaluations.iloc[-1]
    for f in ("comparison.md", "curves.png", "strip.png", "curricular/manifest.json", "vanilla/manifest.json"):
        assert (ROOT / task / f).stat().st_size > 0
