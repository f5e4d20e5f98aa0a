"""bench record: clips of test episodes and CTO replays (headless), their numbers, bad input.

Recording runs ``python -m bench`` in a subprocess: MuJoCo picks its OpenGL backend when it is
first imported, and other tests in this process import it without one.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import imageio.v2 as iio
import numpy as np
import pytest
from PIL import Image, ImageSequence

from bench import record as R
from bench.cli import main
from bench.config import RunSpec
from bench.errors import UserError
from bench.evaluate import TEST_SEED_BASE, load_run, run_episodes
from bench.train import train

ROOT = Path(__file__).resolve().parents[1]
HURDLE_BUFFER = ROOT / "results/cto/hurdle/curricular"
W, H = 96, 64


def _bench(*args, timeout=240, **extra_env):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    env.update(PYTHONPATH=str(ROOT), **extra_env)
    return subprocess.run([sys.executable, "-m", "bench", *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def _frames(path):
    with iio.get_reader(path) as reader:  # (list(reader) asks len() = inf of an MP4 reader)
        return np.stack([f for f in reader])


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("rec") / "results"
    for env, algo in (("Hopper-v5", "ppo"), ("BipedalWalker-v3", "a2c"), ("LaikagoHurdle-v0", "ppo")):
        over = {"net_arch": [8], **({"n_steps": 64, "batch_size": 64, "n_epochs": 1} if algo == "ppo" else {})}
        evals = {"eval_freq": 256, "eval_episodes": 1} if env == "Hopper-v5" else {"eval_freq": 0}  # report needs one
        train(RunSpec(env=env, algo=algo, seed=0, timesteps=256, out=root, overrides=over, progress=False, **evals))
    return root


@pytest.mark.parametrize("env,algo,extra", [("Hopper-v5", "ppo", []), ("BipedalWalker-v3", "a2c", []),
                                            ("LaikagoHurdle-v0", "ppo", ["--task-param", "height=0.3"])])
@pytest.mark.slow
def test_clip_of_a_test_episode_has_one_frame_per_step_and_the_evaluate_return(tiny_runs, tmp_path, env, algo,
                                                                               extra):
    run_dir = tiny_runs / env / algo / "seed0"
    p = _bench("record", "--run", run_dir, "--out", tmp_path, "--size", f"{W}x{H}", *extra)
    assert p.returncode == 0, p.stderr[-2000:]
    stem = "episode-seed1000000" + ("-height0.3" if extra else "")
    info = json.loads((tmp_path / f"{stem}.json").read_text())
    mp4 = _frames(tmp_path / f"{stem}.mp4")
    assert mp4.shape == (info["length"] + 1, H, W, 3) and info["frames"] == info["length"] + 1
    # GIF: every gif_every-th frame (Pillow merges identical neighbours, so count play time, not frames)
    kept, ms = -(-(info["length"] + 1) // info["gif_every"]), R.gif_frame_ms(info["fps"], info["gif_every"])
    with Image.open(tmp_path / f"{stem}.gif") as gif:
        durations = [f.info["duration"] for f in ImageSequence.Iterator(gif)]
        assert gif.size == (W, H) and sum(durations) == kept * ms
    assert mp4.std() > 5  # a picture, not a blank frame
    # the same episode as bench evaluate's test episode 0 (reset seed, VecNormalize, wrapper, options)
    row = run_episodes(load_run(run_dir), 1, options={"height": 0.3} if extra else None)[0]
    assert info["return"] == pytest.approx(row["return"], abs=1e-9) and info["length"] == row["length"]
    if extra:
        assert info["height"] == 0.3 and "is_success" in info


@pytest.mark.slow
def test_default_out_is_the_run_folder_and_the_report_embeds_it_or_records_it(tiny_runs, tmp_path):
    run_dir = tmp_path / "results/Hopper-v5/ppo/seed0"
    shutil.copytree(tiny_runs / "Hopper-v5/ppo/seed0", run_dir)
    p = _bench("record", "--run", run_dir, "--size", f"{W}x{H}")
    assert p.returncode == 0, p.stderr[-2000:]
    assert (run_dir / "videos/episode-seed1000000.mp4").is_file()

    from bench.report.build import compute_report
    from bench.report.render import write_report

    rep = compute_report(tmp_path / "results", episodes=False, reps=20, fast_reps=20)
    write_report(rep, tmp_path / "report")
    md = (tmp_path / "report/report.md").read_text()
    html = (tmp_path / "report/report.html").read_text()
    assert "## Videos" in md and "(videos/Hopper-v5/ppo-seed0.gif)" in md
    assert "data:image/gif;base64," in html
    assert (tmp_path / "report/videos/Hopper-v5/ppo-seed0.mp4").is_file()

    # no clip in the run folder: only --videos records one, into the report's folder
    shutil.rmtree(run_dir / "videos")
    write_report(compute_report(tmp_path / "results", episodes=False, reps=20, fast_reps=20), tmp_path / "plain")
    assert "## Videos" not in (tmp_path / "plain/report.md").read_text()
    p = _bench("report", "--runs", tmp_path / "results", "--report-dir", tmp_path / "rec", "--videos", "--no-episodes-table",
               "--reps", "20", "--fast-reps", "20")
    assert p.returncode == 0, p.stderr[-2000:]
    info = json.loads((tmp_path / "rec/videos/Hopper-v5/ppo-seed0.json").read_text())
    assert info["reset_seed"] == TEST_SEED_BASE and info["frames"] == info["length"] + 1
    assert "(videos/Hopper-v5/ppo-seed0.mp4)" in (tmp_path / "rec/report.md").read_text()
    assert not (run_dir / "videos").exists()


@pytest.mark.slow
def test_buffer_stage_replays_exactly_and_grid_tiles_all_stages(tmp_path):
    p = _bench("record", "--buffer", HURDLE_BUFFER, "--stage", "8", "--out", tmp_path, "--size", f"{W}x{H}",
               "--no-gif")
    assert p.returncode == 0, p.stderr[-2000:]
    info = json.loads((tmp_path / "hurdle-stage8-height0.4.json").read_text())
    assert info["states_match"] and info["is_success"] and info["height"] == 0.4
    assert _frames(tmp_path / "hurdle-stage8-height0.4.mp4").shape == (info["length"] + 1, H, W, 3)
    assert not (tmp_path / "hurdle-stage8-height0.4.gif").exists()

    p = _bench("record", "--buffer", HURDLE_BUFFER, "--all", "--out", tmp_path / "grid", "--size", "32x24",
               "--no-gif")
    assert p.returncode == 0, p.stderr[-2000:]
    info = json.loads((tmp_path / "grid/hurdle-stages-grid.json").read_text())
    assert len(info["stages"]) == 9 and all(s["states_match"] for s in info["stages"])
    longest = max(s["length"] for s in info["stages"]) + 1
    assert _frames(tmp_path / "grid/hurdle-stages-grid.mp4").shape == (longest, 3 * 24, 3 * 32, 3)


# ------------------------------------------------------------------------------ bad input
def _one_error(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    for n in needles:
        assert n in err[0], err[0]


def test_a_run_without_model_is_one_error_line_and_writes_nothing(tiny_runs, tmp_path, capsys):
    run_dir = tmp_path / "run"
    shutil.copytree(tiny_runs / "Hopper-v5/ppo/seed0", run_dir)
    (run_dir / "model.zip").unlink()
    _one_error(capsys, ["record", "--run", str(run_dir)], "no final model.zip")
    assert not (run_dir / "videos").exists()
    _one_error(capsys, ["record", "--run", str(tmp_path / "nowhere")], "not a run folder")


def test_unknown_stage_unwritable_out_and_bad_set_are_one_error_line(tiny_runs, tmp_path, capsys):
    _one_error(capsys, ["record", "--buffer", str(HURDLE_BUFFER), "--stage", "9", "--out", str(tmp_path / "v")],
               "--stage 9", "stages 0-8")
    assert not (tmp_path / "v").exists()
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    _one_error(capsys, ["record", "--buffer", str(HURDLE_BUFFER), "--stage", "0", "--out", str(blocker / "v")],
               "cannot write", "--out")
    run_dir = tiny_runs / "LaikagoHurdle-v0/ppo/seed0"
    _one_error(capsys, ["record", "--run", str(run_dir), "--task-param", "width=1"], "height=V")
    _one_error(capsys, ["record", "--run", str(run_dir), "--task-param", "height=2"], "[0.0, 0.4]")
    _one_error(capsys, ["record", "--run", str(run_dir), "--out", str(blocker / "clip.mp4")], "cannot write")
    _one_error(capsys, ["record", "--run", str(run_dir), "--out", str(blocker / "deeper/still")], "cannot write")
    _one_error(capsys, ["record", "--buffer", str(tmp_path / "none")], "does not exist")
    _one_error(capsys, ["record", "--run", str(run_dir), "--size", "33x20"], "--size")


def test_a_backend_that_cannot_render_is_one_error_line_and_leaves_no_folder(tiny_runs, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(tiny_runs / "Hopper-v5/ppo/seed0", run_dir)
    p = _bench("record", "--run", run_dir, MUJOCO_GL="glx")  # X11 GL without a display
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: no headless OpenGL"), p.stderr
    assert "unset MUJOCO_GL" in lines[0] and not (run_dir / "videos").exists()


def test_no_headless_backend_says_what_to_install(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)  # as in a fresh `bench record` process
    with pytest.raises(UserError) as exc:
        R.choose_mujoco_gl(probe=lambda name: f"{name} missing")
    msg = str(exc.value)
    assert "\n" not in msg and "egl: egl missing" in msg and "osmesa: osmesa missing" in msg
    assert "libosmesa6" in msg and "libegl1" in msg
    assert R.choose_mujoco_gl(probe=lambda name: None if name == "osmesa" else "no") == "osmesa"
    assert os.environ["MUJOCO_GL"] == "osmesa"


def test_gif_keeps_about_gif_fps_and_caption_keeps_the_frame_size():
    assert R.gif_step(125.0) == 10 and R.gif_step(33.3) == 3 and R.gif_step(5.0) == 1
    assert R.gif_frame_ms(125.0, 10) == 80 and R.gif_frame_ms(100 / 3, 3) == 90
    frame = np.zeros((H, W, 3), dtype=np.uint8)
    out = R.caption(frame, ["Hopper-v5 ppo", "return 1.0"])
    assert out.shape == frame.shape and out[:10].max() > 0 and out[-5:].max() == 0


# ----------------------------------------------------------------------- issue 31 / 32 mends
def _ink_gaps(img: np.ndarray, rows: int) -> list[int]:
    """Widths of the runs of blank columns between the first and the last inked column of the top rows."""
    ink = img[:rows].max(axis=(0, 2)) > 200
    cols = np.flatnonzero(ink)
    runs, run = [], 0
    for c in range(cols[0], cols[-1] + 1):
        if ink[c]:
            runs, run = (runs + [run] if run else runs), 0
        else:
            run += 1
    return runs


def test_caption_spaces_are_visible_gaps_wider_than_any_gap_inside_a_word():
    """Burned-in captions read "success no (firstatstep52)", "height0.40 m": the default font's space
    is 2 px, less than some gaps between letters. Now every space is a gap no letter gap reaches."""
    size = max(9, 240 // 22)  # the default 320x240 clip
    text = "success no (first at step 52)  height 0.40 m"
    gaps = _ink_gaps(R.caption(np.zeros((240, 320, 3), np.uint8), [text]), size + 6)
    wide = [g for g in gaps if g >= 0.6 * size]
    assert len(wide) == len(text.replace("  ", " ").split(" ")) - 1 == 8
    assert max(g for g in gaps if g < 0.6 * size) < 0.6 * size - 1  # letters stay visibly closer
    assert max(wide) > 1.8 * min(wide)  # the double space before "height" stays double
    assert R.word_gap(size) >= 0.6 * size


def test_a_negative_seed_is_one_error_line(tmp_path, capsys):
    _one_error(capsys, ["record", "--run", str(tmp_path), "--reset-seed", "-1"], "--reset-seed must be >= 0",
               "got -1")


def test_out_ending_in_mp4_is_the_file_for_run_and_buffer_alike(tmp_path):
    """`--buffer ... --out clip.mp4` made a folder clip.mp4/ while `--run` wrote the file: one rule now."""
    run_dir = tmp_path / "run"
    assert R.out_target(tmp_path / "clip.mp4", run_dir / "videos") == (tmp_path, tmp_path / "clip")
    assert R.out_target(tmp_path / "v", run_dir / "videos") == (tmp_path / "v", None)
    assert R.out_target(None, run_dir / "videos") == (run_dir / "videos", None)
    assert R._out_stems(tmp_path / "c.mp4", run_dir, 7, 2, {}) == [tmp_path / "c-ep0", tmp_path / "c-ep1"]
    p = _bench("record", "--buffer", HURDLE_BUFFER, "--stage", "8", "--out", tmp_path / "clip.mp4", "--size", "32x24",
               "--no-gif")
    assert p.returncode == 0, p.stderr[-2000:]
    assert (tmp_path / "clip.mp4").is_file() and json.loads((tmp_path / "clip.json").read_text())["stage"] == 8
    assert sorted(f.name for f in tmp_path.iterdir()) == ["clip.json", "clip.mp4"]


_WRITE_FOREVER = """
import sys
from pathlib import Path
import numpy as np
from bench.record import ClipWriter
w = ClipWriter(Path(sys.argv[1]), 25.0, gif=False)
frame = np.zeros((32, 32, 3), np.uint8)
while True:
    w.add(frame)
"""


def test_a_killed_recording_leaves_no_temporary_file_after_the_next_one(tmp_path):
    """SIGKILL of bench record mid-clip left `.<clip>.mp4.tmp.mp4` for good: the temporary name now
    carries the writer's PID, and the next clip written in the folder deletes a dead writer's."""
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-c", _WRITE_FOREVER, str(tmp_path / "a")], cwd=ROOT,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        deadline = time.monotonic() + 120
        while not [f for f in tmp_path.glob(".*.tmp.mp4") if f.stat().st_size > 0]:
            assert time.monotonic() < deadline and proc.poll() is None, "the writer never started its clip"
            time.sleep(0.2)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    left = list(tmp_path.glob(".*.tmp.mp4"))
    assert [f.name for f in left] == [f".a.mp4.{proc.pid}.tmp.mp4"]  # what a kill leaves behind
    live = tmp_path / f".b.mp4.{os.getpid()}.tmp.mp4"  # a live writer's file is not touched
    live.write_bytes(b"x")
    (tmp_path / ".c.mp4.tmp.mp4").write_bytes(b"x")  # what a killed older version left for this clip

    w = R.ClipWriter(tmp_path / "c", 25.0, gif=False)
    w.add(np.zeros((32, 32, 3), np.uint8))
    assert w.close() == [tmp_path / "c.mp4"]
    assert sorted(f.name for f in tmp_path.iterdir()) == [live.name, "c.mp4"]
