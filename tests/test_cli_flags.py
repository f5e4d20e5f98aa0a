"""One flag vocabulary across the bench commands (issue 30), and the deprecated old spellings.

The tables here are the test's own (not bench.commands.flags.VOCABULARY), so a change to the
vocabulary has to be made in both places on purpose."""

import re
from pathlib import Path

import pandas as pd
import pytest

from bench import registry
from bench.cli import COMMANDS, build_parser, main
from bench.registry import EnvEntry

#: concept -> {command: flag}: the same concept has the same flag in every command that has it
CONCEPTS = {
    "report folder (tables, figures)": dict.fromkeys(("evaluate", "grid", "report", "tune", "cto"), "--report-dir"),
    "primary output (run folders, clip, export, JSON)":
        dict.fromkeys(("train", "grid", "tune", "cto", "record", "export", "perf"), "--out"),
    "number of test episodes": dict.fromkeys(("evaluate", "grid", "record"), "--episodes"),
    "episodes table to read": {"report": "--episodes-table"},
    "ignore the episodes table": {"report": "--no-episodes-table"},
    "training / optimisation seed": dict.fromkeys(("train", "tune", "cto"), "--seed"),
    "reset seed of the first test episode": {"record": "--reset-seed"},
    "bootstrap seed": {"report": "--bootstrap-seed"},
    "hyperparameter override": dict.fromkeys(("train", "grid", "tune"), "--set"),
    "task parameter": {"record": "--task-param"},
    "no progress output": dict.fromkeys(("train", "evaluate", "grid", "report", "tune", "cto"), "--quiet"),
}

#: (command, arguments it needs, old spelling, new spelling, value or None for a switch, dest, parsed value)
ALIASES = [
    ("grid", [], "--report", "--report-dir", "tabs", "report_dir", Path("tabs")),
    ("cto", ["--task", "hurdle"], "--reports", "--report-dir", "r", "report_dir", Path("r")),
    ("evaluate", [], "--out", "--report-dir", "rep", "report_dir", Path("rep")),
    ("report", [], "--out", "--report-dir", "rep", "report_dir", "rep"),
    ("report", [], "--episodes", "--episodes-table", "e.csv", "episodes_table", "e.csv"),
    ("report", [], "--no-episodes", "--no-episodes-table", None, "no_episodes_table", True),
    ("report", [], "--seed", "--bootstrap-seed", "7", "bootstrap_seed", 7),
    ("record", ["--run", "d"], "--seed", "--reset-seed", "5", "reset_seed", 5),
    ("record", ["--run", "d"], "--set", "--task-param", "height=0.4", "task_param", ["height=0.4"]),
    ("train", ["--algo", "ppo", "--env", "Hopper-v5"], "--no-progress", "--quiet", None, "quiet", True),
]
ALIAS_IDS = [f"{c}{old}" for c, _a, old, *_x in ALIASES]


def _visible_flags(command: str) -> set[str]:
    import argparse

    return {s for a in build_parser().commands[command]._actions if a.help != argparse.SUPPRESS
            for s in a.option_strings}


def _warnings(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("warning:")]


def test_the_vocabulary_table_names_one_concept_per_flag():
    flags = {}
    for concept, per_command in CONCEPTS.items():
        for flag in set(per_command.values()):
            assert flags.setdefault(flag, concept) == concept, f"{flag} means both {flags[flag]!r} and {concept!r}"
        assert len(set(per_command.values())) == 1, f"{concept} has several flags: {per_command}"


@pytest.mark.parametrize("concept", list(CONCEPTS))
def test_a_concept_has_the_same_flag_in_every_command_and_that_flag_nowhere_else(concept):
    flag = next(iter(CONCEPTS[concept].values()))
    having = {c for c in COMMANDS if flag in _visible_flags(c)}
    assert having == set(CONCEPTS[concept]), f"{flag} ({concept})"


def test_counts_are_ints_and_seeds_ints_everywhere():
    import argparse

    for command in COMMANDS:
        for a in build_parser().commands[command]._actions:
            if a.help != argparse.SUPPRESS and {"--episodes", "--seed", "--reset-seed",
                                                "--bootstrap-seed"} & set(a.option_strings):
                assert a.type is int, f"bench {command} {a.option_strings}"


@pytest.mark.parametrize("command, need, old, new, value, dest, parsed", ALIASES, ids=ALIAS_IDS)
def test_old_and_new_spelling_parse_to_the_same_namespace(command, need, old, new, value, dest, parsed, capsys):
    tail = [value] if value is not None else []
    parser = build_parser()
    new_ns = parser.parse_args([command, *need, new, *tail])
    assert _warnings(capsys.readouterr().err) == []
    old_ns = build_parser().parse_args([command, *need, old, *tail])
    assert _warnings(capsys.readouterr().err) == [f"warning: {old} is deprecated; use {new}"]
    assert getattr(new_ns, dest) == parsed
    assert vars(old_ns) == vars(new_ns)


def test_a_repeated_old_flag_warns_once_and_keeps_every_value(capsys):
    ns = build_parser().parse_args(["record", "--run", "d", "--set", "height=0.1", "--set", "x=2", "--seed", "3"])
    assert ns.task_param == ["height=0.1", "x=2"] and ns.reset_seed == 3
    assert _warnings(capsys.readouterr().err) == ["warning: --set is deprecated; use --task-param",
                                                  "warning: --seed is deprecated; use --reset-seed"]


def test_an_old_spelling_keeps_its_type_check(capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["report", "--seed", "x"])
    assert exc.value.code == 2 and "argument --seed: invalid int value: 'x'" in capsys.readouterr().err


@pytest.mark.parametrize("command", sorted({c for c, *_x in ALIASES}))
def test_help_shows_the_new_names_and_not_the_deprecated_ones(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = capsys.readouterr().out
    for c, _need, old, new, *_x in ALIASES:
        if c == command:
            assert new in text
            assert not re.search(re.escape(old) + r"(?![\w-])", text), f"bench {command} --help shows {old}"


@pytest.mark.parametrize("shell", ["bash", "zsh"])
def test_completion_offers_the_new_names_only(shell, capsys):
    assert main(["completion", shell]) == 0
    script = capsys.readouterr().out
    assert "--task-param" in script and "--episodes-table" in script and "--bootstrap-seed" in script
    for old in ("--no-progress", "--reports", "--no-episodes"):
        assert not re.search(re.escape(old) + r"(?![\w-])", script), old
    if shell == "bash":
        record = re.search(r"_shtab_bench_record_option_strings=\(([^)]*)\)", script).group(1).split()
        assert "--reset-seed" in record and "--seed" not in record and "--set" not in record


# ---------------------------------------------------------------- real calls, old and new spelling


@pytest.fixture(scope="module")
def toy_run(tmp_path_factory):
    """One finished A2C run on ToyTarget-v0 (20 steps), trained through ``bench train --quiet``."""
    root = tmp_path_factory.mktemp("flags") / "results"
    assert main(["train", "--algo", "a2c", "--env", "ToyTarget-v0", "--timesteps", "20", "--eval-freq", "0",
                 "--set", "net_arch=[8]", "--out", str(root), "--quiet"]) == 0
    return root


def test_train_quiet_and_no_progress_train_alike(toy_run, tmp_path, capsys):
    capsys.readouterr()
    assert main(["train", "--algo", "a2c", "--env", "ToyTarget-v0", "--timesteps", "20", "--eval-freq", "0",
                 "--set", "net_arch=[8]", "--out", str(tmp_path), "--no-progress"]) == 0
    out, err = capsys.readouterr()
    assert _warnings(err) == ["warning: --no-progress is deprecated; use --quiet"]
    assert "seed 0: complete, 20 steps" in out
    import json

    new = json.loads((toy_run / "ToyTarget-v0/a2c/seed0/manifest.json").read_text())
    old = json.loads((tmp_path / "ToyTarget-v0/a2c/seed0/manifest.json").read_text())
    assert new["status"] == old["status"] == "complete" and new["hyperparams"] == old["hyperparams"]


def test_evaluate_report_dir_and_out_write_the_same_tables(toy_run, tmp_path, capsys):
    argv = ["evaluate", "--runs", str(toy_run), "--episodes", "2", "--quiet"]
    assert main([*argv, "--report-dir", str(tmp_path / "new")]) == 0
    assert _warnings(capsys.readouterr().err) == []
    assert main([*argv, "--out", str(tmp_path / "old")]) == 0
    assert _warnings(capsys.readouterr().err) == ["warning: --out is deprecated; use --report-dir"]
    new, old = (pd.read_csv(tmp_path / d / "episodes.csv") for d in ("new", "old"))
    assert len(new) == 2 and list(new["episode"]) == [0, 1]
    pd.testing.assert_frame_equal(new, old)


def test_report_new_and_old_flags_give_the_same_report(toy_run, tmp_path, capsys):
    assert main(["evaluate", "--runs", str(toy_run), "--episodes", "2", "--quiet",
                 "--report-dir", str(tmp_path / "ev")]) == 0
    common = ["report", "--runs", str(toy_run), "--reps", "20", "--fast-reps", "20", "--quiet"]
    episodes = str(tmp_path / "ev" / "episodes.csv")
    capsys.readouterr()
    assert main([*common, "--episodes-table", episodes, "--bootstrap-seed", "3",
                 "--report-dir", str(tmp_path / "new")]) == 0
    out, err = capsys.readouterr()
    assert _warnings(err) == [] and "scores: test episodes from" in out
    assert main([*common, "--episodes", episodes, "--seed", "3", "--out", str(tmp_path / "old")]) == 0
    out, err = capsys.readouterr()
    assert sorted(_warnings(err)) == ["warning: --episodes is deprecated; use --episodes-table",
                                      "warning: --out is deprecated; use --report-dir",
                                      "warning: --seed is deprecated; use --bootstrap-seed"]
    new, old = (pd.read_csv(tmp_path / d / "tables" / "scores.csv") for d in ("new", "old"))
    assert (new["source"] == "test episodes").all()
    pd.testing.assert_frame_equal(new, old)
    # the run has no periodic evaluation (--eval-freq 0): without the episodes table nothing scores it
    for flag in ("--no-episodes-table", "--no-episodes"):
        assert main([*common, "--episodes-table", episodes, flag, "--report-dir", str(tmp_path / "none")]) == 2
        assert "error: no usable run under" in capsys.readouterr().err


@pytest.mark.parametrize("flag", ["--task-param", "--set"])
def test_record_task_param_is_checked_against_the_env(flag, toy_run, monkeypatch, capsys):
    monkeypatch.setitem(registry.ENVS, "ToyTarget-v0",
                        EnvEntry("ToyTarget-v0", "gymnasium", task_params={"offset": (-0.5, 0.5)}))
    assert main(["record", "--run", str(toy_run / "ToyTarget-v0/a2c/seed0"), flag, "offset=2"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == "error: --task-param offset=2: offset must be in [-0.5, 0.5]"
    assert _warnings(err) == ([] if flag == "--task-param" else ["warning: --set is deprecated; use --task-param"])


@pytest.mark.parametrize("flag", ["--reset-seed", "--seed"])
def test_record_reset_seed_goes_with_run(flag, tmp_path, capsys):
    assert main(["record", "--buffer", str(tmp_path), flag, "4"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == ("error: --episodes, --reset-seed and --task-param go with --run; a buffer "
                                    "replays its stored trajectories")
    assert len(_warnings(err)) == (0 if flag == "--reset-seed" else 1)


@pytest.mark.parametrize("flag", ["--report-dir", "--reports"])
def test_cto_report_dir_is_checked_before_anything_runs(flag, tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["cto", "--task", "hurdle", "--report-only", "--out", str(tmp_path / "o"),
                 flag, str(tmp_path / "file" / "r")]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1].endswith("choose a writable --report-dir")
    assert _warnings(err) == ([] if flag == "--report-dir" else ["warning: --reports is deprecated; use --report-dir"])
    assert not (tmp_path / "o").exists()
