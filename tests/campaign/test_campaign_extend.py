"""A copy step then a grid step at a larger budget (the CTO-RL ablation's 1 M extensions, in small): one
Pendulum-v1 PPO cell of 128 steps, its grid folder copied whole, the copy continued to 256 steps from
its checkpoint while the source stays at 128; then a tiny 2-trial tune step through `bench tune`."""

import pytest

from bench.cli import main
from bench.io import read_json

from .test_campaign_run import GRID  # one Pendulum-v1 PPO cell of 128 steps

pytestmark = pytest.mark.slow  # two trainings in spawned workers, then two tune trials: ~25 s on 2 cores

CAMPAIGN = """steps:
  - name: train
    kind: grid
    grid: grid.yaml
    workers: 1
    out: results/tiny
  - name: copy
    kind: copy
    source: results/tiny
    out: results/tiny.256
  - name: extend
    kind: grid
    grid: grid.yaml
    timesteps: 256
    workers: 1
    out: results/tiny.256
"""
TUNE = """steps:
  - kind: tune
    algo: ppo
    env: Pendulum-v1
    trials: 2
    timesteps: 400
    eval_freq: 200
    eval_episodes: 1
    set: {net_arch: '[8]', n_steps: 200, batch_size: 50, n_epochs: 1}
    storage: results/s.journal
    out: results/tune
    report_dir: reports/tune
"""


def test_a_copied_grid_folder_is_continued_to_the_larger_budget_and_the_source_is_kept(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "grid.yaml").write_text(GRID)
    (tmp_path / "c.yaml").write_text(CAMPAIGN)
    assert main(["campaign", "run", "c.yaml", "--root", "root", "--allow-dirty", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "step copy (left): cp -a root/results/tiny root/results/tiny.256" in out
    cell = "Pendulum-v1/ppo/seed0"
    source, extended = read_json(tmp_path / "root/results/tiny" / cell / "manifest.json"), read_json(
        tmp_path / "root/results/tiny.256" / cell / "manifest.json")
    assert source["steps_done"] == 128 and extended["steps_done"] == 256
    assert len(extended["sessions"]) == 2 and len(source["sessions"]) == 1  # continued, not retrained from 0
    assert read_json(tmp_path / "root/results/tiny.256/grid.json")["grid"]["timesteps"] == 256
    state = read_json(tmp_path / "root/campaign-c.json")["steps"]
    assert state["copy"]["outputs"] == ["root/results/tiny.256/grid.json"] and state["copy"]["seq"] == 2
    assert main(["campaign", "status", "c.yaml", "--root", "root"]) == 0
    assert [line.split()[:2] for line in capsys.readouterr().out.splitlines()] == [
        ["train", "done"], ["copy", "done"], ["extend", "done"]]
    # copying again would throw the continued runs away: refused, nothing touched
    assert main(["campaign", "run", "c.yaml", "--root", "root", "--only", "copy"]) == 2
    assert capsys.readouterr().err == ("error: campaign c, step 'copy': copy target 'root/results/tiny.256' exists; "
                                       "it may hold runs continued since the copy: move it away to copy "
                                       "'root/results/tiny' again\n")
    assert read_json(tmp_path / "root/results/tiny.256" / cell / "manifest.json")["steps_done"] == 256
    assert not list((tmp_path / "root/results").glob(".*copy*"))


def test_a_tune_step_runs_its_study_through_bench_tune(tmp_path, monkeypatch, capsys):
    import optuna

    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.yaml").write_text(TUNE)
    assert main(["campaign", "run", "t.yaml", "--root", "root", "--quiet"]) == 0
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend("root/results/s.journal"))
    study = optuna.load_study(study_name="ppo-Pendulum-v1", storage=storage)
    assert len([t for t in study.trials if t.state.is_finished()]) == 2
    assert (tmp_path / "root/reports/tune/ppo-Pendulum-v1/summary.md").is_file()
    assert read_json(tmp_path / "root/campaign-t.json")["steps"]["tune"]["outputs"] == [
        "root/reports/tune/ppo-Pendulum-v1/summary.md"]
