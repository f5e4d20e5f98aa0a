"""The Ray engine: each cell a Ray task (1 CPU), retried by Ray when its worker dies.

No shared filesystem is assumed: a task unpacks the cell's existing run folder
(when the driver has one, checkpoints included, so interrupted cells resume),
trains and evaluates in a scratch folder, and returns the finished run folder
without ``checkpoints/`` as a tar archive; the driver unpacks it beside the
destination and renames it into place, so ``--out`` never holds a half-written
cell.  Scheduling, retries and worker-death detection are Ray's.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import socket
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Any

from bench.errors import UserError

INSTALL = 'pip install -e ".[ray]"'
MAX_RETRIES = 3  # Ray-level retries of a task whose worker died


def _import_ray():
    try:
        import ray
    except ImportError:
        raise UserError(f"engine ray needs Ray, which is not installed; install it with {INSTALL} "
                        f"(or pip install ray), or use engine local", settings=["engine"]) from None
    return ray


def _reachable(address: str, timeout: float = 3.0) -> None:
    """Fail within seconds when an explicit HOST:PORT (or ray://HOST:PORT) does not answer."""
    if address in ("auto", "local"):
        return
    hostport = address.split("://", 1)[-1].rstrip("/")
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        raise UserError(f"address '{address}' is not auto, HOST:PORT or ray://HOST:PORT; fix it", settings=["address"])
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise UserError(f"no Ray cluster answers at '{address}' ({exc.strerror or exc}); start one with "
                        f"`ray start --head` or pass its address") from None


@contextlib.contextmanager
def _stderr_held():
    """Hold back what is written to file descriptor 2 (Ray's C++ client logs each refused handshake
    there, before Python sees the error) and pass it on only when the block succeeds: a refused
    connection then ends in our one error line."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        os.write(2, held.read())


def pack(folder: Path, skip: tuple[str, ...] = ("checkpoints",)) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for path in sorted(Path(folder).rglob("*")):
            rel = path.relative_to(folder)
            if rel.parts[0] in skip or not path.is_file() or path.name.endswith(".lock"):
                continue
            tar.add(path, arcname=str(rel))
    return buf.getvalue()


def unpack(data: bytes, folder: Path) -> None:
    Path(folder).mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        tar.extractall(folder, filter="data")


def install_folder(data: bytes, dest: Path) -> None:
    """Unpack a returned run folder next to ``dest`` and rename it into place."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    # a driver killed mid-install (SIGKILL skips the finally below) left its staging folder; the grid's
    # out lock makes this driver the folder's only writer, so any earlier one is stale
    for stale in [*dest.parent.glob(f".{dest.name}.incoming.*"), *dest.parent.glob(f".{dest.name}.old.*")]:
        shutil.rmtree(stale, ignore_errors=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.incoming.", dir=dest.parent))
    try:
        unpack(data, tmp)
        os.chmod(tmp, 0o755)  # mkdtemp's 0700 is not a run folder's mode
        old = None
        if dest.exists():
            old = dest.parent / f".{dest.name}.old.{os.getpid()}"
            os.replace(dest, old)
        os.replace(tmp, dest)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


SCRATCH_PREFIX = "bench-cell-"


def remove_stale_scratch(root: Path | None = None) -> list[Path]:
    """Remove the scratch folders of cell tasks that died on this host (a killed Ray worker skips
    its ``finally``): ``bench-cell-<host>-<pid>-*`` whose process is gone.  Run by every cell task."""
    from bench.lock import pid_alive

    root = Path(root or tempfile.gettempdir())
    removed = []
    for path in root.glob(f"{SCRATCH_PREFIX}{socket.gethostname()}-*"):
        pid = path.name[len(SCRATCH_PREFIX) + len(socket.gethostname()) + 1:].split("-", 1)[0]
        if path.is_dir() and pid.isdigit() and int(pid) != os.getpid() and not pid_alive(int(pid)):
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def cell_task(spec, test_episodes: int, train: bool, folder: bytes | None) -> tuple[dict[str, Any], bytes]:
    """Runs on a Ray worker: the cell in a scratch folder; (summary, run folder archive) back."""
    from dataclasses import replace

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from bench.grid.cell import run_cell
    from bench.train import run_dir_for

    remove_stale_scratch()
    scratch = Path(tempfile.mkdtemp(prefix=f"{SCRATCH_PREFIX}{socket.gethostname()}-{os.getpid()}-"))
    try:
        spec = replace(spec, out=scratch, torch_threads=1, progress=False)
        rd = run_dir_for(spec)
        if folder is not None:
            unpack(folder, rd)
        summary = run_cell(spec, test_episodes, train)
        return summary, pack(rd)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


class RayEngine:
    name = "ray"

    def __init__(self, address: str = "auto"):
        self.ray = _import_ray()
        _reachable(address)
        self.address = address
        try:
            with _stderr_held():
                self.ray.init(address=address, ignore_reinit_error=True, log_to_driver=False,
                              include_dashboard=False, logging_level="ERROR")
        except getattr(self.ray.exceptions, "AuthenticationError", ()) as exc:
            reason = str(exc).split(". To connect", 1)[0].strip().rstrip(".")
            raise UserError(f"the Ray cluster at '{address}' did not accept this machine's authentication "
                            f"token ({reason}): copy the output of `ray get-auth-token` on its head to "
                            f"~/.ray/auth_token here, or point RAY_AUTH_TOKEN_PATH at a file holding it") from None
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise UserError(f"cannot connect to the Ray cluster at '{address}' ({first}); start one with "
                            f"`ray start --head` or pass its address") from None

    def run(self, cells, test_episodes: int, progress, on_result) -> None:
        """Run ``cells`` on the cluster; ``on_result`` is :data:`bench.grid.engines.OnResult`."""
        from bench.train import run_dir_for

        ray = self.ray
        remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(cell_task)
        pending: dict[Any, Any] = {}

        def submit(cell) -> None:
            rd = run_dir_for(cell.spec)
            folder = pack(rd, skip=()) if (rd.exists() and (cell.spec.resume or cell.action == "evaluate")) else None
            pending[remote.remote(cell.spec, test_episodes, cell.action != "evaluate", folder)] = cell

        for cell in cells:
            submit(cell)
        progress.update(running=min(len(pending), int(ray.cluster_resources().get("CPU", 1))))
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=2.0)
                for ref in ready:
                    cell = pending.pop(ref)
                    try:
                        summary, data = ray.get(ref)
                    except Exception as exc:  # noqa: BLE001 - the cell's failure, the others go on
                        again = on_result(cell, False, _ray_error(exc))
                    else:
                        install_folder(data, run_dir_for(cell.spec))
                        again = on_result(cell, True, summary)
                    if again is not None:
                        submit(again)
                progress.update(running=min(len(pending), int(ray.cluster_resources().get("CPU", 1))))
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)


def _ray_error(exc: BaseException) -> str:
    cause = getattr(exc, "cause", None)
    if cause is not None:
        from bench.errors import UserError as _UE

        if isinstance(cause, _UE):
            return f"error: {cause}"
        return f"{type(cause).__name__}: {cause}"
    name = type(exc).__name__
    if "WorkerCrashed" in name or "died" in str(exc).lower():
        return f"worker died ({name}, after {MAX_RETRIES} Ray retries)"
    return f"{name}: {str(exc).strip().splitlines()[-1] if str(exc).strip() else ''}"
