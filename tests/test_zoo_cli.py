"""bench list --grids / --spaces, and bench completion bash|zsh (shtab): the generated bash script is
sourced and asked for completions the way bash asks it."""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess

import pytest

from bench.cli import COMMANDS, build_parser, main
from bench.grid.spec import load_grid, shipped_grids
from bench.tune.space import packaged_spaces


def _out(capsys, *argv) -> str:
    assert main(list(argv)) == 0
    return capsys.readouterr().out


def test_list_grids_shows_every_shipped_grid_with_its_size(capsys):
    out = _out(capsys, "list", "--grids")
    assert "Environments" not in out  # only the grids
    for name in shipped_grids():
        g = load_grid(name)
        cells = len(g.envs) * len(g.algos) * len(g.seeds)
        (line,) = [ln for ln in out.splitlines() if ln.split()[:1] == [name]]
        assert f"{cells} cells" in line and f"{g.total_steps():,} steps" in line and f"preset {g.preset}" in line
    smoke = next(ln for ln in out.splitlines() if ln.split()[:1] == ["smoke"])
    assert re.search(r"\b4 cells\s+1,536 steps", smoke)  # 1 env x 2 algos x 2 seeds; 2 x 512 + 2 x 256
    assert "envs Pendulum-v1; algos ppo, sac; seeds 2" in out
    # one column for the counts however long the names (cto-rl-v2-spotstart-pilot), and the old names
    grid_lines = [ln for ln in out.splitlines() if ln.split()[:1] and ln.split()[0] in shipped_grids()]
    assert len(grid_lines) == len(shipped_grids()) and len({ln.index(" cells ") for ln in grid_lines}) == 1
    assert out.splitlines()[-1] == ("Old names, still accepted (deprecated): seed000 = paper-cto-rl, "
                                    "seed001 = paper-tpe, seed002 = paper-pg")


def test_list_spaces_names_the_algorithms_using_each(capsys):
    out = _out(capsys, "list", "--spaces")
    lines = {ln.split()[0]: ln for ln in out.splitlines()[1:-1]}
    assert sorted(lines) == packaged_spaces()
    assert out.splitlines()[-1] == ("Old names, still accepted: seed001_a2c = paper-tpe_a2c, seed001_ppo = "
                                    "paper-tpe_ppo, seed001_sac = paper-tpe_sac, seed001_td3 = paper-tpe_td3")
    assert len({len(ln) - len(ln.split(maxsplit=1)[1]) for ln in lines.values()}) == 1  # one name column
    assert "default of sac, tqc: learning_rate, gamma, tau, batch_size, net_arch" in lines["sac"]
    assert "default of ppo, ppo-lstm:" in lines["ppo"] and "policy_delay" in lines["crossq"]
    assert "replaces ppo's default: learning_rate, gamma, gae_lambda, ent_coef" in lines["paper-tpe_ppo"]


def test_list_grids_with_algo_is_one_line_error(capsys):
    assert main(["list", "--grids", "--algo", "ppo"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "error: bench list --grids/--spaces lists shipped files; pass them without --algo/--env"


def _bash_complete(script: str, words: list[str]) -> list[str]:
    """COMPREPLY of shtab's bash function for the command line ``words`` (the last one being typed)."""
    line = " ".join(words)
    probe = (f'{script}\nCOMP_WORDS=({" ".join(repr(w) for w in words)}); COMP_CWORD={len(words) - 1}; '
             f'COMP_LINE={line!r}; COMP_POINT={len(line)}; _shtab_bench; printf "%s\\n" "${{COMPREPLY[@]}}"')
    proc = subprocess.run(["bash", "-c", probe], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_bash_completion_names_the_subcommands_and_their_flags(capsys):
    script = _out(capsys, "completion", "bash")
    assert sorted(_bash_complete(script, ["bench", ""])) == sorted(COMMANDS)
    assert _bash_complete(script, ["bench", "li"]) == ["list"]
    assert sorted(_bash_complete(script, ["bench", "list", "--"])) == sorted(
        ["--help", "--algo", "--env", "--preset", "--grids", "--spaces"])
    train_flags = {a for act in build_parser().commands["train"]._actions for a in act.option_strings
                   if act.help != argparse.SUPPRESS}  # deprecated spellings are not offered
    assert set(_bash_complete(script, ["bench", "train", "--"])) == {f for f in train_flags if f.startswith("--")}
    assert "--quiet" in train_flags and "--no-progress" not in _bash_complete(script, ["bench", "train", "--no-"])
    assert _bash_complete(script, ["bench", "completion", ""]) == ["bash", "zsh"]
    assert _bash_complete(script, ["bench", "grid", "--engine", ""]) == ["local", "ray"]


def test_zsh_completion_script(capsys):
    script = _out(capsys, "completion", "zsh")
    assert script.startswith("#compdef bench")
    for name in COMMANDS:
        assert re.search(rf"^\s+{name}:'", script, re.M), name  # each subcommand with its help line
    assert "--tensorboard" in script and "--spaces" in script
    if shutil.which("zsh"):
        proc = subprocess.run(["zsh", "-n"], input=script, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr


def test_completion_needs_a_known_shell(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["completion", "fish"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: bench completion: argument shell: invalid choice: 'fish'") and len(err.splitlines()) == 1
