"""The command line: one-line errors with a fix, non-zero exit, nothing half-written."""

import json
import subprocess
import sys

import pytest


def bench(*args, cwd=None):
    proc = subprocess.run([sys.executable, "-m", "bench", *args], capture_output=True, text=True, cwd=cwd)
    return proc.returncode, proc.stdout, proc.stderr


def test_list_shows_envs_algos_and_defaults():
    rc, out, _ = bench("list")
    assert rc == 0
    for name in ("BipedalWalker-v3", "HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "vpg", "trpo", "ppo",
                 "a2c", "sac", "td3", "paper-tpe", "paper-pg", "tuned", "seed001 = paper-tpe", "seed002 = paper-pg"):
        assert name in out
    rc, out, _ = bench("list", "--algo", "ppo", "--env", "Hopper-v5")
    assert rc == 0 and "learning_rate: 9.80828e-05" in out and "n_steps: 512" in out


@pytest.mark.parametrize("args, message", [
    (["--env", "Hoper-v5", "--algo", "ppo", "--timesteps", "10"], "unknown environment 'Hoper-v5': did you mean Hopper-v5"),
    (["--env", "Hopper-v5", "--algo", "ppx", "--timesteps", "10"], "unknown algorithm 'ppx'"),
    (["--env", "Hopper-v5", "--algo", "ppo", "--timesteps", "-5"], "--timesteps must be a positive integer, got -5"),
    (["--env", "Hopper-v5", "--algo", "ppo", "--timesteps", "10", "--set", "gama=0.9"],
     "unknown hyperparameter 'gama' for ppo (--set): did you mean 'gamma'?"),
    (["--env", "Hopper-v5", "--algo", "ppo", "--timesteps", "10", "--set", "batch_size=big"],
     "hyperparameter 'batch_size' (--set) must be int, got 'big'"),
    (["--env", "Hopper-v5", "--algo", "ppo", "--timesteps", "10", "--preset", "seed001"],
     "preset 'seed001' has no hyperparameters for algo 'ppo' on 'Hopper-v5'"),
])
def test_train_bad_input(tmp_path, args, message):
    rc, out, err = bench("train", *args, "--out", str(tmp_path / "r"))
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], err
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_unwritable_out_and_existing_run(tmp_path):
    (tmp_path / "file").write_text("x")
    rc, _, err = bench("train", "--env", "Pendulum-v1", "--algo", "a2c", "--timesteps", "16",
                       "--out", str(tmp_path / "file" / "r"))
    assert rc == 2 and "cannot write to output folder" in err and "writable --out" in err
    common = ["train", "--env", "Pendulum-v1", "--algo", "a2c", "--timesteps", "16", "--eval-freq", "0",
              "--quiet", "--set", "net_arch=[8]", "--out", str(tmp_path / "r")]
    rc, out, _ = bench(*common)
    assert rc == 0 and "seed 0: complete, 20 steps" in out  # whole A2C rollouts of 5
    before = (tmp_path / "r/Pendulum-v1/a2c/seed0/manifest.json").read_text()
    rc, _, err = bench(*common)
    assert rc == 2 and "already exists" in err and "--resume" in err and "--force" in err
    assert (tmp_path / "r/Pendulum-v1/a2c/seed0/manifest.json").read_text() == before  # nothing lost
    rc, _, err = bench(*common, "--resume", "--force")
    assert rc == 2 and "exclude each other" in err


@pytest.mark.slow
def test_two_workers_train_two_seeds(tmp_path):
    rc, out, err = bench("train", "--env", "Pendulum-v1", "--algo", "a2c", "--timesteps", "200", "--seeds", "0-1",
                         "--workers", "2", "--eval-freq", "100", "--eval-episodes", "1", "--set", "net_arch=[8]",
                         "--out", str(tmp_path / "r"))
    assert rc == 0, err
    for seed in (0, 1):
        m = json.loads((tmp_path / f"r/Pendulum-v1/a2c/seed{seed}/manifest.json").read_text())
        assert m["status"] == "complete" and m["seed"] == seed and m["torch_threads"] == 1


def test_evaluate_cli_prints_aggregate_and_lists_skipped(tmp_path):
    (tmp_path / "r/x/ppo/seed0").mkdir(parents=True)
    (tmp_path / "r/x/ppo/seed0/manifest.json").write_text(json.dumps({"env": "x", "algo": "ppo", "seed": 0,
                                                                      "status": "running"}))
    rc, out, err = bench("evaluate", "--runs", str(tmp_path / "r"), "--episodes", "2", "--report-dir", str(tmp_path / "rep"))
    assert rc == 1  # nothing could be evaluated
    assert "run status is 'running'" in (tmp_path / "rep/skipped.md").read_text()


def _one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


@pytest.mark.parametrize("command", ["", "list", "train", "evaluate", "grid", "report", "tune", "cto", "perf"])
def test_argparse_errors_are_one_line(command, capsys):
    from bench.cli import main

    argv = [command, "--no-such-flag"] if command else ["--no-such-flag"]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"bench {command}".strip() + ":" in line and "--help" in line


def test_list_unknown_preset_is_an_error(capsys):
    from bench.cli import main

    assert main(["list", "--preset", "nosuch"]) == 2
    assert "unknown preset 'nosuch'" in _one_error_line(capsys.readouterr().err)


def test_list_algo_env_shows_each_values_source(capsys):
    from bench.cli import main

    assert main(["list", "--algo", "ppo", "--env", "Hopper-v5"]) == 0
    out = capsys.readouterr().out
    assert "[tuned.yaml envs.Hopper-v5.ppo]" in out
    line = next(x for x in out.splitlines() if x.strip().startswith("clip_range_vf:"))
    assert line.endswith("[class default]")
    line = next(x for x in out.splitlines() if x.strip().startswith("learning_rate_schedule:"))
    assert line.endswith("[suite default]")


def test_train_help_lists_every_preset(capsys):
    from bench.cli import main
    from bench.config import available_presets

    with pytest.raises(SystemExit):
        main(["train", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "sb3" in available_presets()
    for name in available_presets():
        assert name in out


@pytest.mark.parametrize("content, message", [
    (b"1: 2\n", "has a key 1 that is not a name"),
    (b"\x00\x01\xff\xfe\x80", "is not a text (UTF-8 YAML) file"),
])
def test_hyperparams_file_bad_content(tmp_path, capsys, content, message):
    from bench.cli import main

    f = tmp_path / "hp.yaml"
    f.write_bytes(content)
    assert main(["train", "--env", "Pendulum-v1", "--algo", "a2c", "--timesteps", "16", "--hyperparams", str(f),
                 "--out", str(tmp_path / "r")]) == 2
    assert message in _one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "r").exists()


def test_train_default_output_is_under_bench_home(tmp_path):
    import os

    env = dict(os.environ, BENCH_HOME=str(tmp_path / "home"))
    proc = subprocess.run([sys.executable, "-m", "bench", "train", "--env", "Pendulum-v1", "--algo", "a2c",
                           "--timesteps", "10", "--eval-freq", "0", "--quiet", "--set", "net_arch=[8]"],
                          capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "home/results/Pendulum-v1/a2c/seed0/manifest.json").is_file()
    assert not (tmp_path / "results").exists()


@pytest.mark.slow
def test_perf_bare_script_takes_the_class_from_the_registry():
    """The bare side of `bench perf` runs any registered algorithm, here our own VPG (in no hand table)."""
    from bench.perf import BARE_SCRIPT, _run

    r = _run(BARE_SCRIPT, "vpg", "Pendulum-v1", 32, 0)
    assert r["steps"] == 4000 and r["elapsed"] > 0  # one default VPG rollout of 4000 steps


def test_learning_starts_warning_is_one_line(tmp_path, capsys):
    from bench.cli import main

    assert main(["train", "--env", "Pendulum-v1", "--algo", "sac", "--timesteps", "50", "--eval-freq", "0",
                 "--quiet", "--set", "buffer_size=1000", "--set", "net_arch=[8]",
                 "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["warning: --timesteps 50 <= learning_starts 100: sac will make no gradient step "
                   "(lower learning_starts with --set or raise --timesteps)"]


def test_main_in_process_restores_the_callers_sigterm_handler():
    """`bench.cli.main()` turns SIGTERM into a clean interrupt only while it runs: a Python program
    that calls it (this test runner) gets its own handler back, so a later SIGTERM is its own."""
    import signal

    from bench.cli import main

    def mine(signum, frame):  # pragma: no cover - never delivered
        pass

    previous = signal.signal(signal.SIGTERM, mine)
    try:
        assert main(["list"]) == 0
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, previous)
