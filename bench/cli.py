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
import sys

from bench import __version__
from bench.errors import UserError

COMMANDS = ("list", "train", "evaluate", "grid", "report", "tune", "cto", "perf")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bench",
        description="RL locomotion benchmark: train, evaluate, tune and report.",
    )
    parser.add_argument("--version", action="version", version=f"bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"bench.commands.{name}")
        except ModuleNotFoundError as exc:  # command not built yet
            if exc.name == f"bench.commands.{name}":
                continue
            raise
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
