"""Atomic file writes: a killed process never leaves a half-written file.

Each writer writes to a temporary file in the destination's folder and then
``os.replace``-s it over the destination (atomic on POSIX filesystems).
"""

from __future__ import annotations

import errno
import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator


@contextmanager
def atomic_path(path: Path | str, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it over ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o644)
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def atomic_write_text(path: Path | str, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def atomic_write_json(path: Path | str, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n")


def atomic_write_csv(path: Path | str, df) -> None:
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False)


def read_json(path: Path | str) -> Any:
    return json.loads(Path(path).read_text())


def read_yaml(path: Path | str, what: str) -> Any:
    """A YAML file's data; a file that is not valid YAML (or not text) is one UserError naming ``what``
    (``grid file``, ``campaign file``) and the path."""
    import yaml

    from bench.errors import UserError

    try:
        return yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UserError(f"{what} '{path}' is not valid YAML ({first}); fix the file") from None


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return repr(obj)


def ensure_writable_dir(folder: Path | str, setting: str = "out") -> None:
    """Create ``folder`` (and parents) and check a file can be written there.

    Raises :class:`bench.errors.UserError` naming the ``setting`` that gave the folder when it
    cannot (a command shows its flag); a full disk's OSError (ENOSPC, EDQUOT) as it is.
    """
    from bench.errors import UserError

    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(folder / ".write-test") as tmp:
            tmp.write_text("ok")
        (folder / ".write-test").unlink()
    except OSError as exc:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise  # a full disk is no bad input: bench.cli's one line, exit 1 (bench.errors.disk_error_line)
        raise UserError(f"cannot write to output folder '{folder}' ({exc.strerror or exc}); "
                        f"choose a writable {setting}", settings=[setting]) from None


def output_root() -> Path:
    """The one root of every command's default outputs: ``$BENCH_HOME`` or ``./runs``.

    Default outputs never land in the committed ``results/`` and ``reports/``
    folders (the repository ignores ``runs/``); a command writes there only when
    the user names them with ``--out`` / ``--report``.
    """
    return Path(os.environ.get("BENCH_HOME") or "runs")
