import json

import numpy as np
import pytest

from bench.cto.buffer import load_buffer
from bench.errors import UserError


def test_tiny_run_files(tiny_run):
    for sub in ("curricular", "vanilla"):
        for f in ("buffer.npz", "buffer.json", "history.csv", "manifest.json", "settings.json", "stages/stage_00.npz"):
            assert (tiny_run / sub / f).exists(), (sub, f)
    for f in ("comparison.csv", "comparison.md", "curves.png"):
        assert (tiny_run / f).stat().st_size > 0
    man = json.loads((tiny_run / "curricular" / "manifest.json").read_text())
    assert man["evaluations"] == 16 and man["heights"] == [0.0, 0.1] and man["seed"] == 0
    assert {"versions", "git_commit", "wall_time_s", "settings"} <= set(man)
    van = json.loads((tiny_run / "vanilla" / "manifest.json").read_text())
    assert van["evaluations"] == 16 and van["heights"] == [0.1]  # same total evaluations, hardest height


def test_buffer_replays_bit_for_bit(tiny_run):
    buf = load_buffer(tiny_run / "curricular", task="hurdle")
    assert len(buf) == 2 and np.allclose(buf.heights, [0.0, 0.1])
    for k in range(len(buf)):
        tr = buf.trajectory(k)
        L = len(tr["actions"])
        assert tr["qpos"].shape == (L + 1, 19) and tr["obs"].shape == (L + 1, 55)
        rep = buf.replay(k)
        assert rep["states_match"]
        assert rep["is_success"] == tr["is_success"]
        assert np.array_equal(rep["rewards"], tr["rewards"])
    assert buf.for_height(0.03) == 1 and buf.for_height(0.0) == 0 and buf.for_height(0.3) == 1


def test_missing_buffer(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        load_buffer(tmp_path / "nothing")


def test_buffer_of_another_task(tiny_run):
    with pytest.raises(UserError, match="is for task 'hurdle', not 'jump_up'"):
        load_buffer(tiny_run / "curricular", task="jump_up")


def _copy(tiny_run, tmp_path):
    d = tmp_path / "b"
    d.mkdir()
    for f in ("buffer.npz", "buffer.json"):
        (d / f).write_bytes((tiny_run / "curricular" / f).read_bytes())
    return d


def test_corrupt_npz(tiny_run, tmp_path):
    d = _copy(tiny_run, tmp_path)
    b = bytearray((d / "buffer.npz").read_bytes())
    b[len(b) // 2] ^= 0xFF
    (d / "buffer.npz").write_bytes(bytes(b))
    with pytest.raises(UserError, match="corrupt"):
        load_buffer(d)


def test_corrupt_manifest(tiny_run, tmp_path):
    d = _copy(tiny_run, tmp_path)
    (d / "buffer.json").write_text("{not json")
    with pytest.raises(UserError, match="not valid JSON"):
        load_buffer(d)
    (d / "buffer.json").write_text(json.dumps({"kind": "something else"}))
    with pytest.raises(UserError, match="not a CTO buffer manifest"):
        load_buffer(d)


def test_inconsistent_arrays(tiny_run, tmp_path):
    """A well-formed npz whose arrays disagree with the manifest (rewritten with a valid checksum)."""
    from bench.cto.buffer import ARRAYS, save_buffer

    buf = load_buffer(tiny_run / "curricular")
    arrays = {k: buf.arrays[k].copy() for k in ARRAYS}
    arrays["length"][0] = 10_000
    man = {k: v for k, v in buf.manifest.items() if k not in ("schema", "kind", "npz_sha256")}
    save_buffer(tmp_path / "buffer.npz", man, arrays)
    with pytest.raises(UserError, match="length 10000 outside"):
        load_buffer(tmp_path)
