"""The flag vocabulary shared by every ``bench`` subcommand, and its deprecated spellings.

One concept, one flag (docs/usage.md, "Flag vocabulary"): ``--report-dir`` is where report tables
and figures go, ``--episodes N`` is always a count, ``--seed`` always a training (or optimisation)
seed, ``--set KEY=VALUE`` always a hyperparameter, ``--quiet`` always silences progress.  The
spellings used before (issue 30) stay accepted, because committed READMEs, scripts and the commands
recorded in run manifests use them: :func:`add_flag` registers such an old spelling as a hidden
second option with the same destination, which behaves exactly as the new one and prints one
``warning: --old is deprecated; use --new`` line on stderr.

Hand-written: argparse (3.11) has no deprecated *alias* of an option (3.13's ``deprecated=True``
deprecates the whole option), and shtab / argcomplete only complete what argparse declares.
"""

from __future__ import annotations

import argparse
import sys
import weakref

#: each concept's flag, and the old spellings (command -> flag) accepted as deprecated aliases
VOCABULARY = {
    "report folder (tables, figures)": ("--report-dir",
                                        {"grid": "--report", "cto": "--reports", "evaluate": "--out",
                                         "report": "--out"}),
    "number of test episodes": ("--episodes", {}),
    "episodes table to read": ("--episodes-table", {"report": "--episodes"}),
    "ignore any episodes table": ("--no-episodes-table", {"report": "--no-episodes"}),
    "training / optimisation seed": ("--seed", {}),
    "first episode's reset seed": ("--reset-seed", {"record": "--seed"}),
    "bootstrap seed": ("--bootstrap-seed", {"report": "--seed"}),
    "hyperparameter override": ("--set", {}),
    "task parameter (reset options)": ("--task-param", {"record": "--set"}),
    "no progress output": ("--quiet", {"train": "--no-progress"}),
}


def deprecated_aliases(command: str) -> dict[str, str]:
    """``{old: new}`` of the deprecated spellings ``bench <command>`` accepts."""
    return {old[command]: new for new, old in VOCABULARY.values() if command in old}


class DeprecatedAlias(argparse.Action):
    """An old spelling of ``target`` (an action of the same parser): warns once per parse on
    stderr, then does exactly what ``target`` does under its own name."""

    def __init__(self, option_strings, dest, target: argparse.Action, **kwargs):
        kwargs.update(nargs=target.nargs, const=target.const, type=target.type, choices=target.choices,
                      metavar=target.metavar)
        super().__init__(option_strings, dest, default=argparse.SUPPRESS, help=argparse.SUPPRESS, **kwargs)
        self.target = target
        self._warned = lambda: None  # weak reference to the namespace last warned about

    def __call__(self, parser, namespace, values, option_string=None):
        if self._warned() is not namespace:  # a repeated old flag (--set twice) warns once
            print(f"warning: {option_string} is deprecated; use {self.target.option_strings[0]}", file=sys.stderr)
            self._warned = weakref.ref(namespace)
        self.target(parser, namespace, values, self.target.option_strings[0])


def add_flag(parser, flag: str, **kwargs) -> argparse.Action:
    """``parser.add_argument(flag, **kwargs)`` plus the old spelling :data:`VOCABULARY` lists for
    this command (``parser.prog``'s last word) as a hidden :class:`DeprecatedAlias` of it."""
    action = parser.add_argument(flag, **kwargs)
    old = [o for o, new in deprecated_aliases(parser.prog.split()[-1]).items() if new == flag]
    if old:
        parser.add_argument(*old, dest=action.dest, action=DeprecatedAlias, target=action)
    return action
