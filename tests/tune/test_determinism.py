"""Trials on the real bench.train.train are reproducible, and a seed is the same seed in any trial.

SB3 seeds the process-wide random/numpy/torch generators when it builds a model, so the
seeds of one trial train in separate processes (objective.run_seeds); trained in threads
of one process they overwrote each other's generators and gave different curves run to run.
"""

from __future__ import annotations

import pandas as pd
import pytest

from bench.tune.objective import TuneSettings, run_seeds

HP = {"n_steps": 64, "batch_size": 32, "n_epochs": 1, "net_arch": [8], "learning_rate": 1e-3}


def _trial(tmp_path, name, seeds, number=0):
    settings = TuneSettings(algo="ppo", env="Pendulum-v1", timesteps=256, seeds=list(seeds), out=tmp_path / name,
                            study_name=name, eval_freq=128, eval_episodes=2, base_hp={})
    reported = []
    lock, infos, errors = run_seeds(settings, HP, number, lambda step, v: reported.append((step, v)) or False)
    assert not errors, errors
    evals = {s: pd.read_csv(settings.trial_dir(number) / f"seed{s}" / "eval.csv") for s in seeds}
    return lock, infos, evals, reported


@pytest.mark.slow
def test_same_trial_twice_and_each_seed_alone_give_identical_evaluations(tmp_path):
    lock_a, infos_a, evals_a, reported_a = _trial(tmp_path, "a", (0, 1))
    lock_b, _, evals_b, reported_b = _trial(tmp_path, "b", (0, 1))
    assert [i["steps_done"] for i in infos_a] == [256, 256]
    assert [s for s, _ in reported_a] == [128, 256]
    assert lock_a.history == lock_b.history and reported_a == reported_b
    for seed in (0, 1):
        pd.testing.assert_frame_equal(evals_a[seed], evals_b[seed])
        assert evals_a[seed]["timesteps"].unique().tolist() == [0, 128, 256]
    # the two seeds really are different runs (not one seed's curve twice)
    assert evals_a[0]["return"].tolist() != evals_a[1]["return"].tolist()
    for seed in (0, 1):  # seed k of the 2-seed trial = seed k trained alone (in this process)
        _, _, alone, _ = _trial(tmp_path, f"alone{seed}", (seed,))
        pd.testing.assert_frame_equal(alone[seed], evals_a[seed])
    assert lock_a.objective == pytest.approx(
        pd.concat(evals_a.values()).query("timesteps > 0").groupby("timesteps")["return"].mean().mean())


def test_an_error_in_a_seed_process_comes_back_and_stops_its_siblings(tmp_path):
    import gymnasium as gym

    from bench.errors import UserError

    # registered in this process only: the spawned seed process cannot make it, and says so
    gym.register("BenchTuneParentOnly-v0", entry_point="toy_env:ToyTarget")
    try:
        settings = TuneSettings(algo="ppo", env="BenchTuneParentOnly-v0", timesteps=64, seeds=[0, 1],
                                out=tmp_path, study_name="e", eval_freq=32, eval_episodes=1, base_hp={})
        lock, infos, errors = run_seeds(settings, HP, 0, lambda step, v: False)
    finally:
        gym.registry.pop("BenchTuneParentOnly-v0")
    assert [i for i, _ in errors] == [0]
    exc = errors[0][1]
    assert isinstance(exc, UserError) and "unknown environment 'BenchTuneParentOnly-v0'" in str(exc)
    assert "Traceback" in exc.remote_traceback
    assert infos[0]["status"] == "failed" and infos[1]["status"] == "not started"
    assert lock.history == []


def test_a_seed_process_killed_mid_trial_comes_back_as_seed_process_died(tmp_path):
    """SIGKILL of one seed's process (what the out-of-memory killer does): the trial's error says which
    seed and which signal, so the objective can tell an outside kill from a bug (and re-queue it)."""
    import os
    import signal
    import threading
    import time

    from bench.tune.objective import SeedPool, SeedProcessDied

    settings = TuneSettings(algo="ppo", env="Pendulum-v1", timesteps=2_000_000, seeds=[0, 1], out=tmp_path,
                            study_name="k", eval_freq=128, eval_episodes=1, base_hp={})
    box = {}
    runner = threading.Thread(target=lambda: box.update(result=run_seeds(settings, HP, 0, lambda step, v: False)))
    runner.start()
    deadline = time.monotonic() + 120
    while not settings.trial_dir(0).joinpath("seed1", "eval.csv").is_file():  # seed 1 is in its lockstep turns
        assert time.monotonic() < deadline and runner.is_alive(), box
        time.sleep(0.05)
    os.kill(SeedPool._current.procs[1].pid, signal.SIGKILL)
    runner.join(timeout=120)
    assert not runner.is_alive()
    lock, infos, errors = box["result"]
    assert [i for i, _ in errors] == [1]
    exc = errors[0][1]
    assert isinstance(exc, SeedProcessDied) and exc.by_signal and exc.exitcode == -9
    assert str(exc) == "seed 1's process died (exit code -9)"
    assert infos[1]["status"] == "failed" and infos[0]["steps_done"] < 2_000_000
    assert SeedPool._current is None  # the broken pool was closed; the next trial starts a fresh one
