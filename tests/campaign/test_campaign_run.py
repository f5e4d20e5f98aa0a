"""``bench campaign run`` end to end on a tiny study (one Pendulum-v1 cell of 128 PPO steps, then its
test episodes): the files and numbers, a rerun that skips, ``--only``, stale steps, ``status``, ``show``."""

import shlex

import pandas as pd
import pytest

from bench.cli import build_parser, main
from bench.io import read_json

pytestmark = pytest.mark.slow  # one spawned training worker, evaluations: ~20 s on 2 cores

GRID = """envs: [Pendulum-v1]
algos: [ppo]
seeds: [0]
timesteps: 128
algo_overrides: {ppo: {n_steps: 64, batch_size: 64, n_epochs: 1, net_arch: [16]}}
eval: {freq: 0}
test_episodes: 1
"""
CAMPAIGN = """description: a tiny study
steps:
  - name: train
    kind: grid
    grid: grid.yaml
    workers: 1
    out: results/tiny
    report_dir: reports/tiny/grid
  - kind: evaluate
    runs: results/tiny
    episodes: EPISODES
    report_dir: reports/tiny/evaluate
"""


def _campaign(tmp_path, episodes: int) -> None:
    (tmp_path / "tiny.yaml").write_text(CAMPAIGN.replace("EPISODES", str(episodes)))


def _run(capsys, *flags) -> list[str]:
    assert main(["campaign", "run", "tiny.yaml", "--root", "root", "--allow-dirty", "--quiet", *flags]) == 0
    return [line for line in capsys.readouterr().out.splitlines() if line.startswith("campaign tiny")]


def _status(capsys) -> dict[str, str]:
    assert main(["campaign", "status", "tiny.yaml", "--root", "root"]) == 0
    return {line.split()[0]: " ".join(line.split()[1:]) for line in capsys.readouterr().out.splitlines()}


def test_a_tiny_campaign_runs_then_skips_reruns_one_step_and_says_which_are_stale(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "grid.yaml").write_text(GRID)
    _campaign(tmp_path, episodes=2)
    assert [s.split()[0] for s in _status(capsys).values()] == ["left", "left"]

    lines = _run(capsys)
    assert lines[0] == ("campaign tiny: step train (left): bench grid --grid grid.yaml --workers 1 --out "
                        "root/results/tiny --report-dir root/reports/tiny/grid")
    assert lines[1].startswith("campaign tiny: step evaluate (left): bench evaluate --runs root/results/tiny")
    run = tmp_path / "root/results/tiny/Pendulum-v1/ppo/seed0"
    assert read_json(run / "manifest.json")["steps_done"] == 128
    grid_ep = pd.read_csv(tmp_path / "root/reports/tiny/grid/episodes.csv")
    ev = pd.read_csv(tmp_path / "root/reports/tiny/evaluate/episodes.csv")
    assert len(grid_ep) == 1 and list(ev["episode"]) == [0, 1] and set(ev["length"]) == {200}
    assert ev["return"][0] == pytest.approx(grid_ep["return"][0])  # the same test seed, the same episode
    state_file = tmp_path / "root/campaign-tiny.json"
    state = read_json(state_file)
    assert {k: (v["kind"], v["seq"]) for k, v in state["steps"].items()} == {"train": ("grid", 1),
                                                                              "evaluate": ("evaluate", 2)}
    assert state["steps"]["evaluate"]["argv"] == ["evaluate", "--runs", "root/results/tiny", "--episodes", "2",
                                                  "--report-dir", "root/reports/tiny/evaluate"]
    assert {s.split()[0] for s in _status(capsys).values()} == {"done"}

    # a second run skips both steps and writes nothing
    before = state_file.read_text()
    lines = _run(capsys)
    assert [line.split(":")[1].strip() for line in lines[:2]] == ["step train", "step evaluate"]
    assert all(": done, skipped" in line for line in lines[:2]) and lines[2].startswith("campaign tiny: 0 steps run")
    assert state_file.read_text() == before

    # --only reruns one step, done or not
    assert _run(capsys, "--only", "evaluate")[0].startswith("campaign tiny: step evaluate (done): bench evaluate")
    assert {k: v["seq"] for k, v in read_json(state_file)["steps"].items()} == {"train": 1, "evaluate": 3}

    # a changed setting makes its step stale; a rerun of an earlier step makes the later ones stale
    _campaign(tmp_path, episodes=3)
    status = _status(capsys)
    assert status["train"].startswith("done finished") and status["evaluate"].startswith(
        "stale its settings changed since it ran (was: bench evaluate --runs root/results/tiny --episodes 2")
    _campaign(tmp_path, episodes=2)
    _run(capsys, "--only", "train")  # the grid skips its complete cell and writes its tables again
    assert _status(capsys)["evaluate"] == "stale step train, before it, ran again after it"
    lines = _run(capsys)
    assert "step train: done, skipped" in lines[0] and "step evaluate (stale)" in lines[1]
    assert {s.split()[0] for s in _status(capsys).values()} == {"done"}

    # a missing output is stale too; show prints the commands the state recorded, each parsing as it is
    (tmp_path / "root/reports/tiny/evaluate/episodes.csv").unlink()
    assert _status(capsys)["evaluate"] == "stale its output root/reports/tiny/evaluate/episodes.csv is missing"
    assert main(["campaign", "show", "tiny.yaml", "--root", "root"]) == 0
    commands = [shlex.split(c) for c in capsys.readouterr().out.splitlines() if not c.startswith("#")]
    recorded = read_json(state_file)["steps"]
    assert [c[1:] for c in commands] == [recorded["train"]["argv"], recorded["evaluate"]["argv"]]
    assert [build_parser().parse_args(c[1:]).command for c in commands] == ["grid", "evaluate"]
