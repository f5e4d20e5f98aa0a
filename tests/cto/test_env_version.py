"""``bench cto --env-version`` and the committed v1 buffers (results/cto-v1/, issue 28)."""

from pathlib import Path

import numpy as np
import pytest

from bench.cto.buffer import load_buffer
from bench.cto.optimize import CTOConfig
from bench.errors import UserError
from bench.io import read_json

ROOT = Path(__file__).resolve().parents[2] / "results"


@pytest.mark.parametrize("task", ["hurdle", "jump_up"])
def test_v0_settings_are_unchanged_so_committed_folders_still_resume(task):
    have = read_json(ROOT / "cto" / task / "curricular" / "settings.json")
    cfg = CTOConfig(**{k: v for k, v in have.items() if k != "mode"})
    assert cfg.env_version == "v0" and cfg.env_id == f"Laikago{'Hurdle' if task == 'hurdle' else 'JumpUp'}-v0"
    assert {"mode": "curricular", **cfg.settings()} == have  # no env_version key for v0


def test_v1_is_part_of_the_settings_and_bad_versions_are_refused():
    cfg = CTOConfig(task="hurdle", env_version="v1")
    assert cfg.env_id == "LaikagoHurdle-v1" and cfg.settings()["env_version"] == "v1"
    with pytest.raises(UserError, match="env_version must be one of v0, v1, got 'v2'"):
        CTOConfig(task="hurdle", env_version="v2").validate()


def _committed_v1():
    return sorted(p.parent for p in (ROOT / "cto-v1").glob("*/curricular/buffer.npz"))


@pytest.mark.parametrize("folder", _committed_v1(), ids=lambda p: p.parent.name)
def test_committed_v1_buffer_replays_on_v1(folder):
    task = folder.parent.name
    buf = load_buffer(folder, task=task)
    assert buf.env_id.endswith("-v1") and len(buf) == 9 and np.isclose(buf.heights[-1], 0.4)
    env = buf.make_env()
    assert (env.unwrapped.model.opt.timestep, env.unwrapped.frame_skip) == (0.005, 6)
    for k in range(len(buf)):
        rep = buf.replay(k, env=env)
        assert rep["states_match"], (task, k, rep["max_state_error"])
        assert rep["is_success"] == bool(buf.arrays["is_success"][k]), (task, k)
    env.close()
