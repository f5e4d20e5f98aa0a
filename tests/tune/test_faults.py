"""bench tune faults (issues 31 and 32): unwritable outputs checked before the study is touched, and
a worker killed from outside exits by whether the study is complete, never with bad input's 2."""

from __future__ import annotations

import queue

import pytest

from bench.cli import main
from bench.tune.study import counts, open_study

from tune_helpers import tune_args


def _lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize("flag", ["--out", "--report-dir"])
def test_an_unwritable_output_is_refused_before_the_study_is_touched(tmp_path, capsys, flag):
    (tmp_path / "file").write_text("x")
    args = tune_args(tmp_path, "ppo", 1, 200, eval_freq=100)
    args[args.index(flag) + 1] = str(tmp_path / "file" / "sub")
    assert main(args) == 2
    lines = _lines(capsys)
    assert len(lines) == 1 and lines[0].startswith("error: cannot write to output folder") \
        and lines[0].endswith(f"choose a writable {flag}"), lines
    assert not (tmp_path / "s.journal").exists()  # no study created, no trial started
    assert not (tmp_path / "results" / "Pendulum-v1").exists()


def test_report_only_and_tables_check_their_folder_first(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["tune", "--report-only", "--env", "Pendulum-v1", "--storage", str(tmp_path / "s.journal"),
                 "--report-dir", str(tmp_path / "file" / "rep")]) == 2
    assert _lines(capsys)[-1].endswith("choose a writable --report-dir")
    assert main(["tune", "--tables", "--env", "Pendulum-v1", "--storage", str(tmp_path / "s.journal"),
                 "--out", str(tmp_path / "file" / "tables")]) == 2
    assert _lines(capsys)[-1].endswith("choose a writable --out")
    assert not (tmp_path / "s.journal").exists()


class _Context:
    """Stands in for multiprocessing's spawn context: worker 0 reports that it had nothing left to do,
    worker 1 is killed (SIGKILL) before it reports, as when a session's end kills the workers."""

    Queue = queue.Queue

    class Process:
        def __init__(self, target, args, name):
            self.kwargs, self.queue = args
            self.exitcode = None

        def start(self):
            if self.kwargs["worker"] == 0:
                self.queue.put((0, {"COMPLETE": 0, "PRUNED": 0, "FAIL": 0}, None))
                self.exitcode = 0
            else:
                self.exitcode = -9

        def is_alive(self):
            return False

        def join(self):
            pass


@pytest.mark.slow
def test_a_worker_killed_after_the_study_completed_exits_0_and_before_exits_1(tmp_path, capsys, monkeypatch):
    assert main(tune_args(tmp_path, "a2c", 1, 200, eval_freq=100)) == 0  # the study holds its 1 trial
    capsys.readouterr()
    monkeypatch.setattr("bench.tune.study.mp.get_context", lambda method: _Context())

    assert main(tune_args(tmp_path, "a2c", 1, 200, "--workers", "2", eval_freq=100)) == 0
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [
        "warning: worker 1 died (exit code -9) after the study reached its 1 trials; nothing is missing"]
    assert "best: trial 0" in captured.out and (tmp_path / "reports/a2c-Pendulum-v1/best.yaml").is_file()

    # the same kill while the study still lacks a trial: a failure (exit 1), not bad input (2)
    assert main(tune_args(tmp_path, "a2c", 2, 200, "--workers", "2", eval_freq=100)) == 1
    assert _lines(capsys) == ["error: worker 1 died (exit code -9); rerun the command to continue the study "
                              "(its trial is retried)"]
    study = open_study(str(tmp_path / "s.journal"), "a2c-Pendulum-v1", None, None)
    assert counts(study)["COMPLETE"] == 1
