"""bench tune --backend sbx: trials and final runs train with SBX's class, the study and every run's
manifest record it, a study is continued only with its own backend; what SBX lacks is one error
line before the study is touched.  The training test needs sbx-rl (not in the `test` extra)."""

from __future__ import annotations

import json

import pytest
import yaml

from bench.cli import main
from bench.tune.study import counts, open_study

from tune_helpers import tune_args

NEEDS_SBX = "sbx-rl (SB3 in JAX) is not in the test extra; `pip install -e .[sbx]` to run this"


def _err(capsys) -> str:
    return capsys.readouterr().err.strip().splitlines()[-1]


@pytest.mark.slow
def test_sbx_sac_trials_and_final_runs_train_with_sbx_and_record_it(tmp_path, capsys):
    sbx = pytest.importorskip("sbx", reason=NEEDS_SBX)
    args = tune_args(tmp_path, "sac", 2, 400, "--backend", "sbx", "--final-test", "--final-seeds", "1",
                     "--test-episodes", "1")
    assert main(args) == 0
    assert "this run: 2 complete, 0 pruned, 0 failed" in capsys.readouterr().out
    study = open_study(str(tmp_path / "s.journal"), "sac-Pendulum-v1", None, None)
    assert counts(study)["COMPLETE"] == 2 and study.user_attrs["backend"] == "sbx"
    tuned = tmp_path / "results" / "Pendulum-v1" / "sac" / "tune-sac-Pendulum-v1"
    runs = [tuned / f"trial{t.number}" / "seed0" for t in study.trials] + [tuned / "final" / "seed1"]
    for run in runs:  # a trial's run ends "stopped" by its objective at the budget, the final run "complete"
        m = json.loads((run / "manifest.json").read_text())
        assert (m["backend"], m["algo_class"], m["steps_done"]) == ("sbx", "sbx:SAC", 400)
        assert m["status"] == ("complete" if run.name == "seed1" else "stopped")
        assert m["versions"]["sbx-rl"] == sbx.__version__
    assert type(sbx.SAC.load(str(runs[-1] / "model.zip"), device="cpu")) is sbx.SAC
    assert study.user_attrs["final_test"]["seeds"] == [1]
    report = tmp_path / "reports" / "sac-Pendulum-v1"
    best = yaml.safe_load((report / "best.yaml").read_text())
    assert best["backend"] == "sbx"
    assert f"--hyperparams {report / 'best.yaml'} --backend sbx\n" in (report / "best.yaml").read_text()
    assert "preset tuned, backend sbx" in (report / "summary.md").read_text()

    # the study is continued only with its own backend
    assert main(tune_args(tmp_path, "sac", 3, 400)) == 2
    assert _err(capsys) == (f"error: study 'sac-Pendulum-v1' in journal file {tmp_path / 's.journal'} was tuned "
                            f"with --backend sbx, not sb3; pass --backend sbx to continue it, or another --study-name")
    assert counts(study)["COMPLETE"] == 2


def test_an_algorithm_sbx_lacks_is_one_error_line_before_any_study(tmp_path, capsys):
    assert main(tune_args(tmp_path, "ppo", 2, 400, "--backend", "sbx")) == 2
    assert _err(capsys) == ("error: algorithm 'ppo' has no sbx implementation (sbx backs sac, td3, tqc, crossq); "
                            "use --backend sb3 or one of those algorithms")
    assert not (tmp_path / "s.journal").exists() and not (tmp_path / "results").exists()


def test_a_search_space_key_sbx_lacks_is_refused_whatever_its_sampled_value(tmp_path, capsys):
    pytest.importorskip("sbx", reason=NEEDS_SBX)
    space = tmp_path / "space.yaml"
    # SB3's SAC default target_update_interval is 1, the first choice: refused all the same
    space.write_text(yaml.safe_dump({"algo": "sac", "space": {
        "target_update_interval": {"type": "categorical", "choices": [1, 2]}}}))
    assert main(tune_args(tmp_path, "sac", 2, 400, "--backend", "sbx", "--space", str(space))) == 2
    assert _err(capsys).startswith("error: hyperparameter 'target_update_interval' (1, from the search space) is "
                                   "not taken by sbx's SAC (sbx-rl ")
    assert not (tmp_path / "s.journal").exists() and not (tmp_path / "results").exists()
