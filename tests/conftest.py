import os
import signal
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


def pytest_configure(config):
    import toy_env

    toy_env.register()


@pytest.fixture(autouse=True)
def _one_torch_thread():
    import torch

    torch.set_num_threads(1)
    yield


@pytest.fixture(autouse=True)
def _signal_handlers_restored():
    """Every test leaves SIGINT / SIGTERM as it found them. An in-process command installs the suite's
    handlers (bench.signals) and a test that stops mid-way may leave SIGINT ignored; a later test's
    ``bench`` subprocess then inherits SIG_IGN and ignores a Ctrl-C (the evaluate Ctrl-C test hung
    120 s in CI), and an in-process handler that marks runs interrupted swallows a later test's Ctrl-C."""
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for sig, handler in before.items():
        if signal.getsignal(sig) is not handler and handler is not None:
            signal.signal(sig, handler)
