import json

import numpy as np
import pytest

from bench.cli import main

from .conftest import TINY


@pytest.mark.parametrize("argv, msg", [
    (["--max-height", "0.5"], "--max-height must be in (0.0, 0.4]"),
    (["--max-height", "-0.1"], "--max-height must be in (0.0, 0.4]"),
    (["--stages", "0"], "--stages must be >= 1, got 0"),
    (["--popsize", "1"], "--popsize must be >= 2"),
    (["--x", "11"], "--x must be in [0, 10]"),
])
def test_bad_input(argv, msg, tmp_path, capsys):
    assert main(["cto", "--task", "hurdle", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and msg in err and "\n" not in err
    assert not (tmp_path / "o").exists()


def test_bad_task(tmp_path, capsys):
    assert main(["cto", "--task", "backflip", "--out", str(tmp_path)]) == 2
    assert "error: --task must be hurdle or jump_up" in capsys.readouterr().err


def test_report_only_without_run(tmp_path, capsys):
    assert main(["cto", "--task", "hurdle", "--report-only", "--out", str(tmp_path)]) == 2
    assert "has no finished curricular and vanilla runs" in capsys.readouterr().err


def test_resume_and_settings_mismatch(tiny_run, capsys):
    # same settings: every stage comes from its checkpoint, same results
    before = json.loads((tiny_run / "curricular" / "buffer.json").read_text())["npz_sha256"]
    assert main(["cto", *TINY, "--out", str(tiny_run)]) == 0
    out = capsys.readouterr().out
    assert "stage 0 h 0.00: resumed from checkpoint" in out and "stage 1 h 0.10: resumed" in out
    assert "vanilla: resumed from checkpoint" in out
    assert json.loads((tiny_run / "curricular" / "buffer.json").read_text())["npz_sha256"] == before
    # --quiet: the same resume prints nothing
    assert main(["cto", *TINY, "--out", str(tiny_run), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    # other settings: refused
    argv = [*TINY, "--out", str(tiny_run)]
    argv[argv.index("--popsize") + 1] = "6"
    assert main(["cto", *argv]) == 2
    err = capsys.readouterr().err
    assert "holds a curricular run with other settings (popsize)" in err


def test_killed_run_resumes_after_last_finished_stage(tiny_run, tmp_path, capsys):
    """Stage 0 checkpointed, stage 1 not (killed): the rerun redoes stage 1 only, identically."""
    import shutil

    d = tmp_path / "run"
    shutil.copytree(tiny_run, d)
    (d / "curricular" / "stages" / "stage_01.npz").unlink()
    for f in ("buffer.npz", "buffer.json", "manifest.json"):
        (d / "curricular" / f).unlink()
    shutil.rmtree(d / "vanilla")
    assert main(["cto", *TINY, "--out", str(d)]) == 0
    out = capsys.readouterr().out
    assert "stage 0 h 0.00: resumed" in out and "stage 1 h 0.10: resumed" not in out
    a = np.load(tiny_run / "curricular" / "buffer.npz")
    b = np.load(d / "curricular" / "buffer.npz")
    assert np.array_equal(a["params"], b["params"]) and np.array_equal(a["objective"], b["objective"])


def test_workers_do_not_change_results(tmp_path):
    from bench.cto.optimize import CTOConfig, run_curriculum

    res = []
    for w in (1, 2):
        cfg = CTOConfig(task="jump_up", stages=2, max_height=0.2, iterations=2, popsize=4, workers=w)
        res.append(run_curriculum(cfg, tmp_path / f"w{w}", log=lambda s: None))
    for a, b in zip(*res):
        assert np.array_equal(a.best_params, b.best_params) and a.best_objective == b.best_objective
        assert [h["gen_best"] for h in a.history] == [h["gen_best"] for h in b.history]


def test_measure_rate_numbers(tmp_path):
    from bench.cto.measure import measure_rate
    from bench.cto.optimize import CTOConfig

    r = measure_rate(CTOConfig(task="hurdle", popsize=4, horizon_steps=20, workers=1), repeats=2)
    assert r["raw_rollout_evals_per_s"] > 0 and r["bench_cto_evals_per_s"] > 0
    assert r["physics_steps_per_eval"] == 300 and 0 < r["ratio"] < 2



class _Killed(Exception):
    pass


class _DiesAfter:
    """An evaluator that raises after ``n`` populations (a killed process)."""

    def __init__(self, ev, n):
        self.ev, self.n, self.task = ev, n, ev.task

    def __call__(self, xs):
        if self.n == 0:
            raise _Killed
        self.n -= 1
        return self.ev(xs)


def test_mid_stage_resume_equals_uninterrupted(tmp_path):
    """Kill a stage after 3 generations (checkpoint every generation): the resumed stage
    ends exactly where an uninterrupted one does."""
    from bench.cto.optimize import CTOConfig, Evaluator, run_stage

    cfg = CTOConfig(task="hurdle", stages=1, max_height=0.1, iterations=5, popsize=4, workers=1)
    ev = Evaluator("hurdle", 0.1, 0.0, cfg.par, 1)
    quiet = dict(log=lambda s: None, partial_every=1)
    try:
        full = run_stage(ev, np.zeros(cfg.par.dim), 0.4, cfg, 0, 7, **quiet)
        p = tmp_path / "p.pkl"
        with pytest.raises(_Killed):
            run_stage(_DiesAfter(ev, 3), np.zeros(cfg.par.dim), 0.4, cfg, 0, 7, partial=p, **quiet)
        assert p.exists()
        resumed = run_stage(ev, np.zeros(cfg.par.dim), 0.4, cfg, 0, 7, partial=p, **quiet)
    finally:
        ev.close()
    assert np.array_equal(full.best_params, resumed.best_params)
    assert [h["gen_best"] for h in full.history] == [h["gen_best"] for h in resumed.history]
    assert resumed.evaluations == full.evaluations == 20 and resumed.iterations == 5


def test_replay_command(tiny_run, capsys):
    assert main(["cto", "--task", "hurdle", "--replay", str(tiny_run / "curricular")]) == 0
    out = capsys.readouterr().out
    assert "hurdle buffer" in out and out.count("states identical True") == 2 and "MISMATCH" not in out


def test_replay_under_another_mujoco_names_both_versions(tiny_run, tmp_path, capsys):
    """A buffer whose states differ from this MuJoCo's by 1e-9 in one coordinate: the stage is a
    MISMATCH with its largest difference, and the last line names the recording MuJoCo."""
    import json

    import mujoco

    from bench.cto.buffer import load_buffer, save_buffer

    buf = load_buffer(tiny_run / "curricular", task="hurdle")
    assert buf.recorded_mujoco == mujoco.__version__ and buf.version_note() == ""
    arrays = {k: v.copy() for k, v in buf.arrays.items()}
    arrays["qpos"][1, 3, 0] += 1e-9
    d = tmp_path / "b"
    d.mkdir()
    keep = {k: v for k, v in buf.manifest.items() if k not in ("schema", "kind", "npz_sha256", "mujoco")}
    save_buffer(d / "buffer.npz", keep, arrays)
    man = json.loads((d / "buffer.json").read_text())
    (d / "buffer.json").write_text(json.dumps({**man, "mujoco": "3.0.0"}))
    assert main(["cto", "--task", "hurdle", "--replay", str(d)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].endswith("states identical True")
    assert lines[2].endswith("states identical False  MISMATCH (largest qpos difference 1e-09)")
    assert lines[-1] == (f"the buffer was recorded under MuJoCo 3.0.0 and this machine has {mujoco.__version__}; "
                         "states replay bit for bit only under the recording version (pip install mujoco==3.0.0)")


@pytest.mark.parametrize("case, msg", [
    ("missing", "does not exist"),
    ("other-task", "is for task 'hurdle', not 'jump_up'"),
    ("corrupt", "is corrupt (checksum differs"),
])
def test_bad_buffer_on_the_command_line(case, msg, tiny_run, tmp_path, capsys):
    import shutil

    d = tmp_path / "run"
    shutil.copytree(tiny_run, d)
    task = "hurdle"
    if case == "missing":
        (d / "curricular" / "buffer.npz").unlink()
    elif case == "other-task":
        task = "jump_up"
    else:
        p = d / "curricular" / "buffer.npz"
        p.write_bytes(p.read_bytes()[:-100])
    for argv in (["--replay", str(d / "curricular")], ["--report-only", "--out", str(d)]):
        assert main(["cto", "--task", task, *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: CTO buffer") and msg in err and "\n" not in err


def test_summarize(tiny_run, tmp_path, capsys):
    import pandas as pd

    assert main(["cto", "--task", "hurdle", "--summarize", str(tiny_run), "--report-dir", str(tmp_path)]) == 0
    df = pd.read_csv(tmp_path / "seeds.csv")
    assert list(df.task) == ["hurdle"] and list(df.seed) == [0] and list(df.evaluations) == [16]
    assert {"curricular_hardest_solved", "vanilla_hardest_solved", "vanilla_evals_to_hardest_success"} <= set(df)
    assert "| hurdle | 0 | 16 |" in (tmp_path / "seeds.md").read_text()
    assert main(["cto", "--task", "hurdle", "--summarize", str(tmp_path / "none")]) == 2
    assert "has no finished curricular and vanilla runs" in capsys.readouterr().err


@pytest.mark.parametrize("argv, msg", [
    (["--sigma0", "nan"], "--sigma0 must be a finite number > 0, got nan"),
    (["--sigma-warm", "inf"], "--sigma-warm must be a finite number > 0, got inf"),
    (["--x", "nan"], "--x must be in [0, 10]"),
])
def test_non_finite_settings_write_nothing(argv, msg, tmp_path, capsys):
    assert main(["cto", "--task", "hurdle", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and msg in err and "\n" not in err
    assert not (tmp_path / "o").exists()


def test_unwritable_out_is_one_line_error(capsys):
    assert main(["cto", "--task", "hurdle", "--stages", "1", "--out", "/proc/x"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: cannot write to output folder '/proc/x'") and "\n" not in err


def test_default_out_is_under_bench_home(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("BENCH_HOME", str(tmp_path / "home"))
    assert main(["cto", "--task", "hurdle", "--report-only"]) == 2
    assert f"{tmp_path / 'home' / 'cto' / 'hurdle'} has no finished" in capsys.readouterr().err
