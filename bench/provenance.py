"""What a manifest records about where a number came from."""

from __future__ import annotations

import os
import platform
import re
import socket
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

PACKAGES = ("locomotion-bench", "stable-baselines3", "sb3-contrib", "torch", "gymnasium", "mujoco",
            "box2d", "numpy", "optuna", "pandas", "rliable", "cmaes", "cloudpickle")
# cloudpickle: SB3 pickles a model's non-tensor attributes (schedules, spaces) with it into model.zip
PACKAGE_DIRS = ("bench", "envs", "studies")
"""The suite's package folders: an untracked file there (a preset, a grid, a module) changes what runs,
so it makes the tree dirty; untracked files elsewhere (notes, outputs) do not."""


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def git_commit(root: Path | None = None) -> str | None:
    """The suite's git commit (with ``-dirty`` when the tree has changes), if known.

    Dirty: a change to any tracked file, or an untracked (not ignored) file under
    :data:`PACKAGE_DIRS`, which the recorded commit could not reproduce.  ``root``: the tree
    (default: this suite's)."""
    root = Path(root) if root is not None else Path(__file__).resolve().parent.parent
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                             timeout=5, check=True).stdout.strip()
        tracked = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                                 capture_output=True, text=True, timeout=5).stdout.strip()
        untracked = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all", "--",
                                    *PACKAGE_DIRS], cwd=root, capture_output=True, text=True, timeout=5).stdout
        dirty = tracked or any(line.startswith("??") for line in untracked.splitlines())
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


# instruction-set extensions that change which float kernels torch / numpy / MuJoCo run
# (and so the last bits of a result): SSE/AVX/AVX-512/AMX/FMA on x86, NEON/SVE on ARM
_SIMD_FLAG = re.compile(r"^(sse\w*|ssse3|avx\w*|fma\w*|f16c|amx\w*|asimd\w*|neon|sve\w*)$")


def cpu_info(cpuinfo: str | None = None) -> dict[str, object]:
    """CPU model and SIMD flags from ``/proc/cpuinfo`` (Linux); ``platform`` elsewhere."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            cpuinfo = ""
    model, flags = None, []
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if model is None and key in ("model name", "hardware", "cpu model"):
            model = value.strip()
        elif not flags and key in ("flags", "features"):
            flags = sorted(f for f in value.split() if _SIMD_FLAG.match(f))
    out: dict[str, object] = {"cpu_model": model or platform.processor() or None, "cpu_simd_flags": flags}
    torch = sys.modules.get("torch")  # only when already imported (training imports it)
    if torch is not None and hasattr(torch.backends, "cpu"):
        out["torch_cpu_capability"] = torch.backends.cpu.get_cpu_capability()
    return out


def host_info() -> dict[str, object]:
    return {"hostname": socket.gethostname(), "platform": platform.platform(),
            "cpu_count": os.cpu_count(), "processor": platform.machine(), **cpu_info()}


def now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def command_line() -> str:
    """The command as typed, its absolute paths shown as records show them (:mod:`bench.paths`)."""
    from bench.paths import shown_arg

    return " ".join([Path(sys.argv[0]).name, *(shown_arg(a) for a in sys.argv[1:])])
