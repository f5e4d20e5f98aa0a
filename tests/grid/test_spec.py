"""Grids as data: shipped grids, validation against the registries, one-line errors."""

from __future__ import annotations

import pytest

from bench.cli import main
from bench.errors import BenchWarning, UserError
from bench.grid.spec import ALIASES, budget_note, load_grid, shipped_grids


def _write(tmp_path, text):
    path = tmp_path / "g.yaml"
    path.write_text(text)
    return path


def test_shipped_grids_and_their_budgets():
    assert {"main", "smoke", "paper-cto-rl", "paper-tpe", "paper-pg"} <= set(shipped_grids())
    main_ = load_grid("main")
    assert main_.envs == ("Hopper-v5",) and main_.algos == ("vpg", "trpo", "ppo", "a2c", "sac", "td3")
    assert main_.seeds == (0, 1) and main_.timesteps == 20_000 and main_.smoke_budget
    assert len(main_.specs("x")) == 12
    s1 = load_grid("paper-tpe")
    assert s1.preset == "paper-tpe" and len(s1.seeds) >= 3 and s1.envs == ("BipedalWalker-v3",)
    for algo in ("ppo", "a2c"):
        assert s1.budget("BipedalWalker-v3", algo) >= 1_000_000
    for algo in ("sac", "td3"):
        assert s1.budget("BipedalWalker-v3", algo) >= 300_000
    s2 = load_grid("paper-pg")
    assert s2.preset == "paper-pg" and len(s2.seeds) >= 5 and set(s2.algos) == {"vpg", "trpo", "ppo"}
    assert all(s2.budget(e, a) >= 300_000 for e in s2.envs for a in s2.algos)
    try:
        s0 = load_grid("paper-cto-rl")
    except UserError as exc:  # cto-rl not registered in this checkout: a one-line error naming it
        assert "cto-rl" in str(exc) and "\n" not in str(exc)
    else:
        assert set(s0.algos) == {"cto-rl", "ppo"} and set(s0.envs) == {"LaikagoJumpUp-v0", "LaikagoHurdle-v0"}
    smoke = load_grid("smoke")
    assert len(smoke.specs("x")) == 4 and smoke.total_steps() == 2 * 512 + 2 * 256


def test_budget_note_says_what_the_budget_means():
    lines = budget_note(load_grid("main"))
    assert "Hopper-v5 vpg: 20000 steps = 5 policy updates (rollouts of 4000 steps)" in lines
    assert any(line.startswith("Hopper-v5 sac: 20000 steps = 10000 random steps before learning starts")
               for line in lines)


def test_per_env_algo_budgets_and_overrides(tmp_path):
    g = load_grid(_write(tmp_path, "envs: [Pendulum-v1]\nalgos: [ppo, sac]\nseeds: [3]\ntimesteps: 1000\n"
                                   "budgets: {Pendulum-v1/sac: 300}\noverrides: {gamma: 0.9}\n"
                                   "algo_overrides: {ppo: {n_steps: 64}}\n"))
    specs = {s.algo: s for s in g.specs(tmp_path)}
    assert specs["ppo"].timesteps == 1000 and specs["sac"].timesteps == 300 and specs["sac"].seed == 3
    assert specs["ppo"].overrides == {"gamma": 0.9, "n_steps": 64} and specs["sac"].overrides == {"gamma": 0.9}


@pytest.mark.parametrize("text, message", [
    ("envs: [Pendulum-v1]\nalgos: [ppo, nosuch]\ntimesteps: 10\n", "unknown algorithm 'nosuch'"),
    ("envs: [Hoper-v5]\nalgos: [ppo]\ntimesteps: 10\n", "unknown environment 'Hoper-v5': did you mean"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: 10\nseed: 3\n", "unknown key 'seed' in grid"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: 0\n", "'timesteps' in grid"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: -5\n", "must be a positive integer, got -5"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: 10\nbudgets: {Pendulum-v1: 0}\n", "'budgets.Pendulum-v1'"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: 10\nbudgets: {Hopper-v5: 5}\n", "names no env"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: 10\noverrides: {nsteps: 5}\n", "override 'nsteps'"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\ntimesteps: 10\nalgo_overrides: {ppo: {gama: 1}}\n",
     "unknown hyperparameter 'gama' for ppo"),
    ("envs: [Pendulum-v1]\nalgos: [ppo]\n", "has no 'timesteps'"),
    ("- a\n- b\n", "must be a YAML mapping"),
    ("envs: [Pendulum-v1\n", "is not valid YAML"),
])
def test_bad_grid_files_are_one_line_errors(tmp_path, capsys, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(UserError, match=message.replace("(", r"\(").replace("[", r"\[")):
        load_grid(path)
    assert main(["grid", "--grid", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()  # nothing written


def test_unknown_grid_name_lists_the_closest(capsys, tmp_path):
    assert main(["grid", "--grid", "seed02", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "unknown grid 'seed02': did you mean paper-pg" in err and err.count("\n") == 1  # an old name's match


@pytest.mark.parametrize("name", shipped_grids())
def test_every_shipped_grid_loads_under_its_name_and_none_is_named_like_a_seed(name):
    grid = load_grid(name)
    assert grid.name == name and grid.envs and grid.algos and grid.total_steps() > 0
    assert name not in ALIASES and not name.startswith("seed")


@pytest.mark.parametrize("old, new", sorted(ALIASES.items()))
def test_an_old_grid_name_loads_the_renamed_file_with_one_warning_line(old, new, tmp_path, capsys):
    with pytest.warns(BenchWarning, match=f"^grid {old} is deprecated; use {new}$"):
        grid = load_grid(old)
    # the same grid, under its old name (its default --out folder and table captions as before)
    assert grid.name == old and grid.source == load_grid(new).source
    assert grid.to_dict() == {**load_grid(new).to_dict(), "name": old}
    assert main(["grid", "--grid", old, "--status", "--out", str(tmp_path / "g")]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [f"warning: grid {old} is deprecated; use {new}"]
    assert captured.out.startswith(f"grid {old} in ") and not (tmp_path / "g").exists()
    assert main(["grid", "--grid", new, "--status", "--out", str(tmp_path / "g")]) == 0
    assert capsys.readouterr().err == ""  # the new name: no warning


@pytest.mark.parametrize("grid", ["paper-pg", "seed002"])
def test_a_committed_grid_record_with_the_old_preset_name_is_the_same_grid(grid, tmp_path, capsys):
    """results/seed002/grid.json records preset seed002, the grid file says paper-pg (the same preset,
    bench.config.PRESET_ALIASES): --status and --tables on that folder take the grid by either name."""
    import json
    import shutil
    from pathlib import Path

    recorded = Path(__file__).resolve().parents[2] / "results" / "seed002" / "grid.json"
    assert json.loads(recorded.read_text())["grid"]["preset"] == "seed002"
    (tmp_path / "g").mkdir()
    shutil.copy(recorded, tmp_path / "g" / "grid.json")
    assert main(["grid", "--grid", grid, "--status", "--out", str(tmp_path / "g")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"grid {grid} in ") and out[-1].startswith("done 0, running 0, failed 0, left 45 of 45 cells")
    # another preset is another grid still
    assert main(["grid", "--grid", grid, "--preset", "tuned", "--status", "--out", str(tmp_path / "g")]) == 2
    assert "whose preset differ from the grid asked for ('paper-pg', not 'tuned')" in capsys.readouterr().err


def test_non_positive_budget_flag(capsys, tmp_path):
    assert main(["grid", "--timesteps", "0", "--out", str(tmp_path / "o")]) == 2
    assert "'timesteps'" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_algos_flag_runs_a_subset_of_a_grid_with_other_algorithms_overrides(tmp_path, capsys):
    """--algos ppo on a grid whose overrides are for other algorithms too: the ppo cells plan with
    the grid's ppo-applicable overrides, the others are dropped (not 'a hyperparameter of none')."""
    import argparse

    from bench.commands.grid import resolve_grid

    path = _write(tmp_path, "envs: [Pendulum-v1]\nalgos: [ppo, sac]\ntimesteps: 1000\n"
                            "overrides: {gamma: 0.9, tau: 0.01}\nalgo_overrides: {sac: {buffer_size: 5000}}\n")
    args = argparse.Namespace(grid=str(path), envs=None, algos="ppo", seeds=None, set=None, timesteps=None,
                              preset=None, episodes=None, eval_freq=None)
    grid = resolve_grid(args)
    assert grid.algos == ("ppo",) and grid.overrides == {"gamma": 0.9} and grid.algo_overrides == {}
    assert [s.overrides for s in grid.specs(tmp_path)] == [{"gamma": 0.9}] * 2
    args.set = ["tau=0.02"]  # an explicit --set still names the algorithms it reaches
    with pytest.raises(UserError, match="tau"):
        resolve_grid(args)
