"""``bench train``'s flags come from RunSpec's fields (bench.commands.flags.add_spec_flags), and library
errors name settings, not flags: ``bench`` shows a setting as its command's flag (issue 29)."""

import argparse
import ast
import dataclasses
import re
from pathlib import Path

import pytest

from bench.cli import build_parser, main
from bench.commands.flags import TRAIN_NO_FLAG, add_spec_flags, spec_flag, spec_from_args
from bench.config import RunSpec, parse_set
from bench.errors import UserError, name_flags

ROOT = Path(__file__).resolve().parents[1]

#: every visible flag of `bench train` before its flags were built from RunSpec (none may disappear)
TRAIN_FLAGS = {"-h", "--help", "--algo", "--env", "--seed", "--seeds", "--workers", "--timesteps", "--preset",
               "--hyperparams", "--set", "--out", "--eval-freq", "--eval-episodes", "--checkpoint-freq",
               "--checkpoint-minutes",
               "--tensorboard", "--resume", "--force", "--quiet", "--threads", "--backend", "--track",
               "--tracking-uri"}


def _actions(command: str) -> dict[str, argparse.Action]:
    return {s: a for a in build_parser().commands[command]._actions if a.help != argparse.SUPPRESS
            for s in a.option_strings}


# ------------------------------------------------------------------------------- flags from RunSpec
def test_every_runspec_field_has_a_train_flag_or_is_excluded_with_a_reason():
    actions = _actions("train")
    fields = {f.name: f for f in dataclasses.fields(RunSpec)}
    assert set(TRAIN_NO_FLAG) <= set(fields) and all(TRAIN_NO_FLAG.values())
    for name, f in fields.items():
        if name in TRAIN_NO_FLAG:
            assert spec_flag(name) not in actions, f"{name} is excluded but has {spec_flag(name)}"
            continue
        assert spec_flag(name) in actions, f"RunSpec.{name} has no flag in bench train"
        assert f.metadata["help"] and actions[spec_flag(name)].help, name
    assert set(actions) == TRAIN_FLAGS


@pytest.mark.parametrize("command, flag, dest, type_, default, choices, metavar", [
    ("train", "--timesteps", "timesteps", int, None, None, None),
    ("train", "--seed", "seed", int, 0, None, None),
    ("train", "--checkpoint-minutes", "checkpoint_minutes", float, 5.0, None, None),
    ("train", "--hyperparams", "hyperparams", Path, None, None, "FILE"),
    ("train", "--set", "set", None, [], None, "KEY=VALUE"),
    ("train", "--threads", "threads", int, 1, None, None),
    ("train", "--preset", "preset", str, "tuned", None, None),
    ("train", "--backend", "backend", str, "sb3", ("sb3", "sbx"), None),
    ("train", "--track", "track", str, None, ("mlflow", "wandb"), None),
    ("train", "--tracking-uri", "tracking_uri", str, None, None, "URI"),
    ("train", "--quiet", "quiet", None, False, None, None),
    ("grid", "--timesteps", "timesteps", int, None, None, None),
    ("grid", "--preset", "preset", str, None, None, None),
    ("grid", "--backend", "backend", str, None, ("sb3", "sbx"), None),
    ("grid", "--out", "out", Path, None, None, None),
    ("grid", "--set", "set", None, [], None, "KEY=VALUE"),
    ("tune", "--algo", "algo", str, None, None, None),
    ("tune", "--seed", "seed", int, 0, None, None),
    ("tune", "--eval-episodes", "eval_episodes", int, None, None, None),
    ("tune", "--preset", "preset", str, "tuned", None, None),
])
def test_the_runspec_flags_keep_their_dest_type_default_and_choices(command, flag, dest, type_, default, choices,
                                                                    metavar):
    a = _actions(command)[flag]
    assert (a.dest, a.type, a.default, a.choices, a.metavar) == (dest, type_, default, choices, metavar)
    assert not a.required


def test_help_texts_name_flags_and_defaults():
    actions = _actions("train")
    assert actions["--resume"].help == "continue an interrupted run, or extend a finished one to --timesteps"
    assert actions["--timesteps"].help == ("training budget in environment steps (default: n_timesteps of an "
                                           "rl-zoo3 --hyperparams file)")
    assert actions["--threads"].help == "torch intra-op threads for a single run (default 1)"
    assert actions["--quiet"].help == "no progress bar"
    assert actions["--algo"].required and actions["--env"].required
    assert _actions("grid")["--quiet"].help == "no progress and no per-cell lines"
    assert _actions("tune")["--seed"].help == "first training seed of every trial; also seeds the sampler (default 0)"


def test_a_new_runspec_field_gets_its_flag_with_no_edit_of_the_command():
    @dataclasses.dataclass
    class Wider(RunSpec):
        new_knob: int = dataclasses.field(default=3, metadata={"help": "a new knob"})
        new_switch: bool = dataclasses.field(default=False, metadata={"help": "a new switch"})

    from bench.cli import Parser

    p = Parser(prog="bench train")
    actions = add_spec_flags(p, spec_class=Wider)
    assert set(actions) == {f.name for f in dataclasses.fields(Wider)}
    knob = actions["new_knob"]
    assert (knob.option_strings, knob.type, knob.default) == (["--new-knob"], int, 3)
    assert knob.help == "a new knob (default 3)"
    spec = spec_from_args(p.parse_args(["--env", "E", "--algo", "a", "--new-knob", "7", "--new-switch"]), Wider)
    assert (spec.new_knob, spec.new_switch, spec.env, spec.seed) == (7, True, "E", 0)
    assert p.setting_flags["new_knob"] == "--new-knob" and p.setting_flags["torch_threads"] == "--threads"


def _spec_as_before(args, timesteps: int) -> RunSpec:
    """bench train's RunSpec as commands/train.py built it by hand before its flags came from RunSpec."""
    from bench.config import default_results

    return RunSpec(env=args.env, algo=args.algo.lower(), seed=args.seed, timesteps=timesteps,
                   preset=args.preset, hyperparams_file=args.hyperparams, overrides=parse_set(args.set),
                   out=args.out or default_results(), eval_freq=args.eval_freq, eval_episodes=args.eval_episodes,
                   checkpoint_freq=args.checkpoint_freq, checkpoint_minutes=args.checkpoint_minutes,
                   tensorboard=args.tensorboard, resume=args.resume, force=args.force,
                   progress=not args.quiet, torch_threads=args.threads,
                   track=args.track, tracking_uri=args.tracking_uri, backend=args.backend)


class _Captured(Exception):
    pass


@pytest.mark.parametrize("argv, expected", [
    (["--algo", "PPO", "--env", "Hopper-v5", "--timesteps", "1000"],
     {"algo": "ppo", "timesteps": 1000, "seed": 0, "preset": "tuned", "overrides": {}, "progress": True,
      "torch_threads": 1, "checkpoint_minutes": 5.0, "backend": "sb3", "hyperparams_file": None}),
    (["--algo", "sac", "--env", "Pendulum-v1", "--seed", "3", "--timesteps", "500", "--preset", "sb3",
      "--hyperparams", "h.yml", "--set", "learning_rate=1e-3", "--set", "net_arch=[8]", "--out", "o",
      "--eval-freq", "0", "--eval-episodes", "2", "--checkpoint-freq", "100", "--checkpoint-minutes", "0.5",
      "--tensorboard", "--resume", "--quiet", "--threads", "2", "--backend", "sbx", "--track", "mlflow",
      "--tracking-uri", "u"],
     {"seed": 3, "preset": "sb3", "hyperparams_file": Path("h.yml"), "overrides": {"learning_rate": "1e-3",
      "net_arch": [8]}, "out": Path("o"), "eval_freq": 0, "eval_episodes": 2, "checkpoint_freq": 100,
      "checkpoint_minutes": 0.5, "tensorboard": True, "resume": True, "force": False, "progress": False,
      "torch_threads": 2, "backend": "sbx", "track": "mlflow", "tracking_uri": "u"}),
    (["--algo", "a2c", "--env", "Pendulum-v1", "--timesteps", "64", "--no-progress", "--force"],
     {"progress": False, "force": True, "resume": False, "eval_freq": None, "track": None}),
], ids=["defaults", "every-flag", "deprecated-alias"])
def test_train_command_lines_build_the_same_runspec_as_before(argv, expected, monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("BENCH_HOME", str(tmp_path))
    seen = []

    def fake_train(spec, *a, **k):
        seen.append(spec)
        raise _Captured

    monkeypatch.setattr("bench.train.train", fake_train)
    with pytest.raises(_Captured):
        main(["train", *argv])
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning:")]
    assert warnings == (["warning: --no-progress is deprecated; use --quiet"] if "--no-progress" in argv else [])
    spec = seen[0]
    args = build_parser().parse_args(["train", *argv])
    assert spec == _spec_as_before(args, int(argv[argv.index("--timesteps") + 1]))
    assert {k: getattr(spec, k) for k in expected} == expected
    if "--out" not in argv:
        assert spec.out == tmp_path / "results"


# ------------------------------------------------------------------ library errors name settings
FLAG = re.compile(r"(?<![\w-])--(?:[a-z][a-z0-9-]*|\{)")  # --name, or a --{...} built from a name


def _errors_naming_flags() -> list[str]:
    """Each ``raise UserError/ValueError/CommandFailed(message)`` under bench/ outside the CLI layer
    (bench/commands/, bench/cli.py) whose message names a ``--flag`` outside backquotes (a quoted
    command such as `bench train --resume` is an example to type, not a setting).  Left out on purpose:
    the ``main()`` of a module run as a script (``python -m bench.cto.harvest``): that main is its CLI."""
    found = []
    for path in sorted((ROOT / "bench").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel.startswith("bench/commands/") or rel == "bench/cli.py":
            continue
        src = path.read_text(encoding="utf-8")
        tree = ast.parse(src)
        in_main = {id(n) for f in ast.walk(tree) if isinstance(f, ast.FunctionDef) and f.name == "main"
                   for n in ast.walk(f)}
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call) and node.exc.args):
                continue
            name = getattr(node.exc.func, "id", getattr(node.exc.func, "attr", ""))
            if name not in ("UserError", "ValueError", "CommandFailed", "Refusal") or id(node) in in_main:
                continue
            message = re.sub(r"`[^`]*`", "", ast.get_source_segment(src, node.exc.args[0]))
            if FLAG.search(message):
                found.append(f"{rel}:{node.lineno}: {sorted(set(FLAG.findall(message)))}")
    return found


def test_no_library_error_names_a_cli_flag():
    assert _errors_naming_flags() == []


@pytest.mark.parametrize("field, value, message", [
    ("timesteps", 0, "timesteps must be a positive integer, got 0"),
    ("eval_freq", -1, "eval_freq must be >= 0 (0 disables evaluation), got -1"),
    ("seed", -1, "seed must be >= 0, got -1"),
    ("torch_threads", 0, "torch_threads must be an integer >= 1 (torch threads of the run), got 0"),
    ("backend", "jax", "unknown backend 'jax'; use one of sb3, sbx"),
    ("tracking_uri", "x", "tracking_uri needs track mlflow or track wandb; add one or leave tracking_uri out"),
])
def test_a_library_call_names_the_field_not_the_flag(field, value, message, tmp_path):
    from bench.preflight import check_spec

    with pytest.raises(UserError) as err:
        check_spec(RunSpec(env="Pendulum-v1", algo="ppo", out=tmp_path, **{field: value}))
    assert str(err.value) == message and "--" not in str(err.value)
    assert field in err.value.settings or field == "backend"


def test_library_helpers_name_their_setting(tmp_path):
    from bench.config import check_budget
    from bench.grid.pool import parse_seeds
    from bench.io import ensure_writable_dir

    with pytest.raises(UserError, match=r"^overrides expects key=value, got 'lr' \(e.g. overrides "):
        parse_set(["lr"])
    with pytest.raises(UserError, match=r"^eval_episodes 10000001 is past any machine's budget .* eval_episodes$"):
        check_budget("eval_episodes", 10_000_001)
    with pytest.raises(UserError, match=r"^seeds must look like 0-4 or 0,2,5, got 'x'$"):
        parse_seeds("x")
    (tmp_path / "file").write_text("")
    with pytest.raises(UserError, match=r"choose a writable report_dir$") as err:
        ensure_writable_dir(tmp_path / "file" / "sub", "report_dir")
    assert err.value.settings == ("report_dir",)


@pytest.mark.parametrize("argv, line", [
    (["--timesteps", "0"], "error: --timesteps must be a positive integer, got 0"),
    (["--timesteps", "64", "--threads", "0"],
     "error: --threads must be an integer >= 1 (torch threads of the run), got 0"),
    (["--timesteps", "64", "--tracking-uri", "x"],
     "error: --tracking-uri needs --track mlflow or --track wandb; add one or leave --tracking-uri out"),
    (["--timesteps", "64", "--set", "lr"],
     "error: --set expects key=value, got 'lr' (e.g. --set learning_rate=3e-4)"),
    (["--timesteps", "64", "--eval-episodes", "20000000"],
     "error: --eval-episodes 20000000 is past any machine's budget (at most 10,000,000); pass a smaller "
     "--eval-episodes"),
])
def test_bench_train_prints_one_error_line_naming_the_flag(argv, line, tmp_path, capsys):
    assert main(["train", "--algo", "ppo", "--env", "Pendulum-v1", "--out", str(tmp_path / "r"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [line]
    assert not (tmp_path / "r").exists()


def test_name_flags_replaces_whole_setting_words_only():
    flags = {"out": "--out", "torch_threads": "--threads", "tensorboard": "--tensorboard"}
    text = ("out 'out' out/x --out torch_threads torch_threads_x tensorboard needs the TensorBoard package; "
            "`pip install tensorboard` .[tensorboard] (out)")
    assert name_flags(text, flags) == ("--out 'out' out/x --out --threads torch_threads_x --tensorboard needs the "
                                       "TensorBoard package; `pip install tensorboard` .[tensorboard] (--out)")
    err = UserError("out and timesteps", settings=["out"])
    assert err.shown({"out": "--out", "timesteps": "--timesteps"}) == "--out and timesteps"  # only what it lists
