"""The ``bench`` command.

Each subcommand lives in its own module under :mod:`bench.commands` and
exposes ``add_parser(subparsers)``, which registers an ``argparse`` parser and
sets ``func`` (``args -> int`` exit status) as its default.  Command modules
import their heavy dependencies (torch, SB3, Optuna, matplotlib) inside
``func`` so that ``bench --help`` stays fast.

Adding a command = adding one module and one name to ``COMMANDS``.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import warnings

from bench import __version__
from bench.errors import BenchWarning, CommandFailed, UserError, disk_error_line, parser_flags
from bench.signals import terminate_as_interrupt

COMMANDS = ("list", "train", "evaluate", "grid", "report", "tune", "cto", "perf", "record", "completion", "export",
            "campaign")


class Parser(argparse.ArgumentParser):
    """argparse with the suite's error format: one ``error:`` line naming the
    command and pointing to its ``--help``, exit status 2 (no usage block).
    Subparsers inherit the class, so every subcommand behaves the same.  Abbreviated long
    options are refused (``allow_abbrev=False``): a typo such as ``--timestep 5`` must never
    silently become ``--timesteps 5``."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        print(f"error: {self.prog}: {message}; see `{self.prog} --help`", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="bench",
        description="RL locomotion benchmark: train, evaluate, tune and report.",
    )
    parser.add_argument("--version", action="version", version=f"bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"bench.commands.{name}").add_parser(sub)
    parser.commands = dict(sub.choices)
    return parser



def check_budgets(args) -> None:
    """UserError for any parsed count above :data:`bench.config.BUDGET_LIMITS` (``--timesteps``,
    ``--episodes``, ...: whichever options of those names the command has)."""
    from bench.config import check_budget

    for dest, value in vars(args).items():
        check_budget(dest, value)


def _show_warning(message, category, filename, lineno, file=None, line=None, _default=warnings.showwarning):
    """BenchWarning as one ``warning: ...`` line on stderr; every other warning as Python shows it."""
    if issubclass(category, BenchWarning):
        print(f"warning: {message}", file=sys.stderr if file is None else file)
    else:
        _default(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    warnings.showwarning = _show_warning
    with terminate_as_interrupt():  # `kill`, `timeout`, a scheduler's cancel: the same clean stop as Ctrl-C
        return _run(argv)


def _run(argv: list[str] | None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # name the subcommand whose --help lists the valid arguments
        command = parser.commands.get(getattr(args, "command", None), parser)
        command.error(f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        check_budgets(args)
        return int(args.func(args) or 0)
    except (UserError, CommandFailed) as exc:
        print(f"error: {exc.shown(parser_flags(parser.commands[args.command]))}", file=sys.stderr)
        return exc.exit_status
    except OSError as exc:
        line = disk_error_line(exc)
        if line is None:
            raise
        print(f"error: {line}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        terminated = str(exc) == f"signal {signal.SIGTERM.value}"
        print("interrupted (SIGTERM)" if terminated else "interrupted", file=sys.stderr)
        return 143 if terminated else 130  # the shell's 128 + signal number


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
