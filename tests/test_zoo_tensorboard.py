"""--tensorboard: the periodic evaluation as eval/ scalars at the steps of eval.csv, read back with
TensorBoard's own EventAccumulator."""

from __future__ import annotations

import pandas as pd
import pytest

from bench.config import RunSpec
from bench.train import train

event_accumulator = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")


def _scalars(run_dir) -> dict[str, list[tuple[int, float]]]:
    (folder,) = [p for p in (run_dir / "tensorboard").iterdir() if p.is_dir()]  # SB3's <ALGO>_1
    acc = event_accumulator.EventAccumulator(str(folder))
    acc.Reload()
    return {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


def _expected(evals: pd.DataFrame, column: str) -> list[tuple[int, float]]:
    means = evals.groupby("timesteps")[column].mean()
    return [(int(step), float(v)) for step, v in means.items()]


def test_eval_scalars_match_eval_csv_with_success_rate(tmp_path):
    # ToyLoose-v0 reports info["is_success"] (some episodes succeed, some do not)
    spec = RunSpec(env="ToyLoose-v0", algo="ppo", seed=0, timesteps=256, out=tmp_path, eval_freq=64, eval_episodes=4,
                   overrides={"n_steps": 64, "batch_size": 64, "n_epochs": 1, "net_arch": [8]}, tensorboard=True,
                   progress=False)
    result = train(spec)
    evals = pd.read_csv(result.run_dir / "eval.csv")
    assert sorted(evals["timesteps"].unique()) == [0, 64, 128, 192, 256]
    tb = _scalars(result.run_dir)
    for tag, column in [("eval/mean_return", "return"), ("eval/mean_length", "length"),
                        ("eval/success_rate", "is_success")]:
        got, want = tb[tag], _expected(evals.astype({"is_success": float}), column)
        assert [s for s, _ in got] == [s for s, _ in want], tag
        assert [v for _, v in got] == pytest.approx([v for _, v in want], rel=1e-6), tag
    assert 0.0 < evals["is_success"].mean() < 1.0  # a real rate, not a constant
    assert "train/loss" in tb  # SB3's own training scalars are still written


def test_no_success_rate_where_the_env_reports_none(tmp_path):
    spec = RunSpec(env="Pendulum-v1", algo="sac", seed=0, timesteps=300, out=tmp_path, eval_freq=150, eval_episodes=1,
                   overrides={"learning_starts": 100, "batch_size": 32, "buffer_size": 1000, "net_arch": [8]},
                   tensorboard=True, progress=False)
    result = train(spec)
    tb = _scalars(result.run_dir)
    evals = pd.read_csv(result.run_dir / "eval.csv")
    assert tb["eval/mean_return"] == [(s, pytest.approx(v, rel=1e-6)) for s, v in _expected(evals, "return")]
    assert [s for s, _ in tb["eval/mean_length"]] == [0, 150, 300]
    assert "eval/success_rate" not in tb
