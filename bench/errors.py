"""The exception types that turn into a clean one-line CLI error, and the one line of a full disk."""

import errno

#: errors of a full or read-only disk: one line, exit 1 (not bad input, not a bug)
DISK_ERRORS = {errno.ENOSPC: "No space left on device", errno.EDQUOT: "Disk quota exceeded",
               errno.EROFS: "Read-only file system"}


class _NamesSettings(Exception):
    """An error whose message may name settings (:attr:`settings`) that a command shows as flags."""

    def __init__(self, message: str = "", *, settings: tuple[str, ...] | list[str] = ()):
        super().__init__(message)
        self.settings = tuple(settings)

    def shown(self, flags: dict[str, str]) -> str:
        """The message with each setting of :attr:`settings` that ``flags`` maps (name -> flag) shown
        as its flag."""
        return name_flags(str(self), {s: flags[s] for s in self.settings if s in flags})


class UserError(_NamesSettings):
    """Bad input from the user: printed as ``error: <message>`` with exit status 2.

    The message must name what is wrong and how to fix it, on one line.  Library code names a
    setting by its own name (a :class:`bench.config.RunSpec` field, a function's parameter: ``timesteps
    must be a positive integer``), never by a command's flag, and lists the names it uses in
    ``settings``; ``bench`` prints such a message with each listed name (a whole word of it) replaced
    by the command's flag for it (:meth:`shown`: ``--timesteps must be a positive integer``).
    """

    exit_status = 2


class CommandFailed(_NamesSettings):
    """A command that could not finish for a reason outside the user's input (e.g. a worker
    killed from outside): printed as ``error: <message>`` with exit status 1; its ``settings`` as
    :class:`UserError`'s."""

    exit_status = 1


class BenchWarning(UserWarning):
    """Something the user should know that does not stop the command (e.g. a budget
    that ends before learning starts); ``bench`` prints it as one ``warning:`` line."""


def parser_flags(parser) -> dict[str, str]:
    """How an argparse ``parser`` spells each setting a library error may name: the destination of
    each of its visible options (``eval_freq`` -> ``--eval-freq``), and its ``setting_flags`` where
    it has them (RunSpec fields: ``torch_threads`` -> ``--threads``, see
    :func:`bench.commands.flags.add_spec_flags`)."""
    import argparse

    flags = {a.dest: a.option_strings[0] for a in parser._actions
             if a.option_strings and a.help != argparse.SUPPRESS and a.dest != "help"}
    return {**flags, **getattr(parser, "setting_flags", {})}


def name_flags(text: str, flags: dict[str, str]) -> str:
    """``text`` with each whole-word occurrence of a name of ``flags`` replaced by its flag (never
    inside a longer name, a flag, a path, a quoted value or code: ``'out'``, ``--out``, ``out/x`` and
    a command in backquotes stay; the match is case-sensitive, so "TensorBoard" is not the setting
    ``tensorboard``)."""
    import re

    if not flags:
        return text
    pattern = "|".join(re.escape(n) for n in sorted(flags, key=len, reverse=True))
    return re.sub(rf"(?<![\w\-'./`\[])({pattern})(?![\w\-'/`\]]|\.\w)", lambda m: flags[m.group(1)], text)


def disk_error_line(exc: BaseException) -> str | None:
    """The one line of a full or read-only disk error (``No space left on device writing 'f'; ...``),
    as ``bench.cli`` and the workers of ``bench train --seeds`` / ``bench evaluate --workers`` say it;
    None for any other exception."""
    if not isinstance(exc, OSError) or exc.errno not in DISK_ERRORS:
        return None
    where = f" writing '{exc.filename}'" if exc.filename else ""
    return (f"{exc.strerror or DISK_ERRORS[exc.errno]}{where}; free space or choose another --out, "
            f"then rerun (files written before are kept)")


def failure_line(exc: BaseException) -> str:
    """How a worker reports the exception that ended its task, on one line: ``error: <reason>`` for
    bad input, a command that failed and a full disk (the reasons ``bench`` itself prints),
    ``<Type>: <message>`` for anything else."""
    disk = disk_error_line(exc)
    if disk is not None:
        return f"error: {disk}"
    if isinstance(exc, (UserError, CommandFailed)):
        return "error: " + " ".join(str(exc).split())
    return f"{type(exc).__name__}: {exc}"
