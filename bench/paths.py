"""How records name paths: never an absolute path of the machine that wrote them.

Every file the suite writes (episodes tables, manifests' ``command``, ``grid.json``, logs,
report headers) names a path with :func:`shown_path`, and every reader that follows a recorded
path resolves it with :func:`resolve_recorded` against the folder it belongs to. The rules
(docs/run-folder.md, "Paths in records"):

1. a path under the ``root`` it was found in (``--runs`` of ``bench evaluate``, a grid's or a
   study's ``--out``) is recorded relative to that root (``Hopper-v5/ppo/seed0``);
2. otherwise a path the user typed relative is recorded as typed (``results/grid``);
3. otherwise an absolute path under the current folder is recorded relative to it, one under the
   suite's own checkout (its shipped grids) relative to that;
4. otherwise only its name (``/somewhere/else/runs`` -> ``runs``).

Hand-written: no library offers this policy.
"""

from __future__ import annotations

import os
from pathlib import Path, PurePosixPath

SUITE_ROOT = Path(__file__).resolve().parent.parent
"""The folder holding the ``bench`` package (a checkout's root, or site-packages)."""


def _under(path: Path, base: Path) -> str | None:
    try:
        rel = path.relative_to(base)
    except ValueError:
        return None
    return rel.as_posix() or "."


def shown_path(path, root=None) -> str:
    """``path`` as a record names it (rules 1-4 of this module); POSIX separators."""
    p = Path(path)
    if root is not None:
        r = Path(root)
        for a, b in ((p, r), (Path(os.path.abspath(p)), Path(os.path.abspath(r)))):
            rel = _under(a, b)
            if rel is not None:
                return rel
    if not p.is_absolute():
        return p.as_posix()
    p = Path(os.path.abspath(p))
    for base in (Path.cwd(), SUITE_ROOT):
        rel = _under(p, base)
        if rel is not None:
            return rel
    return p.name or "."


def shown_arg(arg: str) -> str:
    """A command-line word with an absolute path in it (``/x/runs``, ``--out=/x/runs``) shown by
    :func:`shown_path`; other words unchanged."""
    flag, eq, value = arg.partition("=") if arg.startswith("-") else ("", "", arg)
    if not value.startswith("/"):
        return arg
    return f"{flag}{eq}{shown_path(value)}"


def resolve_recorded(recorded, base) -> Path:
    """The path a record names, resolved against the folder ``base`` it belongs to (the runs root
    of an episodes table, the folder of the file that holds it). Absolute paths of older records
    are taken as they are."""
    p = PurePosixPath(str(recorded))
    return Path(str(p)) if p.is_absolute() else Path(base) / Path(str(p))
