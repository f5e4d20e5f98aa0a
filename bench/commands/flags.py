"""The flag vocabulary shared by every ``bench`` subcommand, and its deprecated spellings.

One concept, one flag (docs/usage.md, "Flag vocabulary"): ``--report-dir`` is where report tables
and figures go, ``--episodes N`` is always a count, ``--seed`` always a training (or optimisation)
seed, ``--set KEY=VALUE`` always a hyperparameter, ``--quiet`` always silences progress.  The
spellings used before (issue 30) stay accepted, because committed READMEs, scripts and the commands
recorded in run manifests use them: :func:`add_flag` registers such an old spelling as a hidden
second option with the same destination, which behaves exactly as the new one and prints one
``warning: --old is deprecated; use --new`` line on stderr.

The flags of :class:`bench.config.RunSpec`'s fields are built from the fields themselves
(:func:`add_spec_flags`: name, type, default, ``metadata["help"]``) and read back into a RunSpec by
:func:`spec_from_args`, so ``bench train`` has a flag for every field with no list of its own.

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


def add_flag(parser, flag: str, into=None, **kwargs) -> argparse.Action:
    """``parser.add_argument(flag, **kwargs)`` (or ``into.add_argument``: a group of ``parser``) plus
    the old spelling :data:`VOCABULARY` lists for this command (``parser.prog``'s last word) as a
    hidden :class:`DeprecatedAlias` of it."""
    action = (into or parser).add_argument(flag, **kwargs)
    old = [o for o, new in deprecated_aliases(parser.prog.split()[-1]).items() if new == flag]
    if old:
        parser.add_argument(*old, dest=action.dest, action=DeprecatedAlias, target=action)
    return action


# ----------------------------------------------------------------- flags built from RunSpec's fields
#: the RunSpec fields whose flag is not ``--<field-with-dashes>``: the spellings users have always typed
SPEC_FLAGS = {"hyperparams_file": "--hyperparams", "overrides": "--set", "progress": "--quiet",
              "torch_threads": "--threads"}

#: RunSpec fields ``bench train`` has no flag for, each with the reason (empty: every field has one; a
#: field listed here is filled by the command itself, see tests/test_cli_spec_flags.py)
TRAIN_NO_FLAG: dict[str, str] = {}


def spec_flag(name: str) -> str:
    """The flag of the RunSpec field ``name``."""
    return SPEC_FLAGS.get(name, "--" + name.replace("_", "-"))


def _dest(name: str) -> str:
    return spec_flag(name)[2:].replace("-", "_")


def _spec_fields(spec_class=None) -> dict:
    import dataclasses
    import typing

    if spec_class is None:
        from bench.config import RunSpec as spec_class
    hints = typing.get_type_hints(spec_class)
    return {f.name: (f, hints[f.name]) for f in dataclasses.fields(spec_class)}


def _base_type(hint):
    """``int`` of ``int | None``, ``dict`` of ``dict[str, Any]``; the hint itself otherwise."""
    import types
    import typing

    origin = typing.get_origin(hint)
    if origin is dict:
        return dict
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    return args[0] if origin in (typing.Union, types.UnionType) and len(args) == 1 else hint


def add_spec_flags(parser, names=None, *, help: dict[str, str] | None = None, defaults: dict | None = None,
                   default_help: dict[str, str] | None = None, groups: dict | None = None,
                   spec_class=None) -> dict[str, argparse.Action]:
    """The flags of the RunSpec fields ``names`` (default: every field not in :data:`TRAIN_NO_FLAG`)
    on ``parser``, each built from its field: the flag :func:`spec_flag`, the type (``bool``: a switch;
    a default-True ``bool``: a switch that turns it off; ``dict``: repeatable ``KEY=VALUE``), the
    default (a field without one is required, a ``default_factory`` shows as None), ``choices`` and
    ``metavar`` of its metadata, and its help with ``(default X)`` added.  ``help`` replaces a field's
    text where the command gives it another meaning (``bench grid --timesteps``: every cell's budget),
    ``defaults`` its default, ``default_help`` the default's wording; ``groups`` puts a flag into an
    argparse group (``--seed`` beside ``--seeds``).  Deprecated spellings come from :func:`add_flag`.
    Records ``parser.setting_flags`` (field -> flag), which ``bench.cli`` uses to name the flag of a
    setting a library error names.  Returns ``{field: action}``."""
    import dataclasses

    fields, done = _spec_fields(spec_class), getattr(parser, "setting_flags", {})
    names = [n for n in fields if n not in TRAIN_NO_FLAG and n not in done] if names is None else list(names)
    help, defaults, default_help, groups = help or {}, defaults or {}, default_help or {}, groups or {}
    flags, actions = {n: spec_flag(n) for n in fields}, {}
    for name in names:
        f, hint = fields[name]
        meta, kind = f.metadata, _base_type(hint)
        has_default = f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        default = defaults.get(name, f.default if f.default is not dataclasses.MISSING else None)
        text = help.get(name, meta.get("help", name.replace("_", " ")))
        kwargs: dict = {}
        if kind is bool:
            kwargs["action"] = "store_true"
            if f.default is True:
                text = help.get(name, meta.get("help_off", f"turn off: {text}"))
            default = None
        elif kind is dict:
            kwargs.update(action="append", default=[], metavar=meta.get("metavar", "KEY=VALUE"))
            default = None
        else:
            kwargs.update(type=kind, default=default, choices=meta.get("choices"))
            if meta.get("metavar"):
                kwargs["metavar"] = meta["metavar"]
            if not has_default and name not in defaults:
                kwargs["required"] = True
        shown = default_help.get(name, f"default {default:g}" if isinstance(default, float)
                                 else f"default {default}" if default not in (None, "") else "")
        text = f"{text} ({shown})" if shown else text
        kwargs["help"] = text.format_map(flags).replace("%", "%%")
        actions[name] = add_flag(parser, spec_flag(name), into=groups.get(name), **kwargs)
    parser.setting_flags = {**getattr(parser, "setting_flags", {}), **{n: spec_flag(n) for n in names}}
    return actions


def spec_from_args(args, spec_class=None, **given):
    """The RunSpec of a parsed ``bench train`` namespace: each field from its flag's value (``KEY=VALUE``
    items through :func:`bench.config.parse_set`, a turn-off switch negated, None for a field that
    takes no None: the field's default), ``given`` (values the command works out) first."""
    from bench.config import parse_set

    fields, values = _spec_fields(spec_class), dict(given)
    for name, (f, hint) in fields.items():
        if name in values or not hasattr(args, _dest(name)):
            continue
        value, kind = getattr(args, _dest(name)), _base_type(hint)
        if kind is dict:
            value = parse_set(value)
        elif kind is bool and f.default is True:
            value = not value
        if value is None and hint is kind:  # not Optional: the flag's "not given"
            continue
        values[name] = value
    if spec_class is None:
        from bench.config import RunSpec as spec_class
    return spec_class(**values)
