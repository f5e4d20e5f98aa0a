"""``bench completion bash|zsh``: a shell completion script for every subcommand and flag.

The script is generated from the parser itself by shtab (so a new command or flag is in it
without an edit here); install it with ``eval "$(bench completion bash)"`` in ``~/.bashrc``, or
``bench completion zsh > "${fpath[1]}/_bench"`` for zsh.
"""

from __future__ import annotations

import argparse

SHELLS = ("bash", "zsh")


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("completion", help="print a shell completion script (bash or zsh)",
                       description="Print a completion script for the bench command (subcommands and flags). "
                                   "bash: eval \"$(bench completion bash)\" in ~/.bashrc; "
                                   "zsh: bench completion zsh > \"${fpath[1]}/_bench\".")
    p.add_argument("shell", choices=SHELLS, help="the shell to complete in")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    import shtab

    from bench.cli import build_parser

    print(shtab.complete(build_parser(), shell=args.shell))
    return 0
