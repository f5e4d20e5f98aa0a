"""bench.runfolder: the run folder's file names, its one manifest reader, its status, the
exists / resume / force decision and the run finders; and that no other module names the manifest.

The messages asserted here are the ones the readers gave before they shared :class:`RunFolder`
(evaluate, report/data, grid/state, train's resume check, the exists error), byte for byte.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.errors import UserError
from bench.runfolder import MANIFEST, ManifestError, RunFolder, candidate_runs, changed_hyperparams, find_runs

BENCH = Path(__file__).resolve().parents[1] / "bench"

# Modules that may still name "manifest.json", each with its reason (keep this short: a run-folder
# reader added elsewhere goes through RunFolder instead).
ALLOWED = {
    "bench/runfolder.py": "the one place that names a run folder's files",
    "bench/cto/buffer.py": "a CTO folder's own manifest (another folder kind: docs/run-folder.md, CTO folders)",
    "bench/cto/report.py": "a CTO folder's own manifest",
    "bench/cto/run.py": "a CTO folder's own manifest",
    "bench/commands/cto.py": "a CTO folder's own manifest",
}


def _manifest(tmp_path: Path, data, name: str = "seed0") -> Path:
    rd = tmp_path / name
    rd.mkdir(parents=True)
    (rd / MANIFEST).write_text(data if isinstance(data, str) else json.dumps(data))
    return rd


def test_only_the_run_folder_module_names_the_manifest_file():
    naming = {p.relative_to(BENCH.parent).as_posix() for p in BENCH.rglob("*.py") if "manifest.json" in p.read_text()}
    assert naming - set(ALLOWED) == set(), "use bench.runfolder.RunFolder (or MANIFEST) instead"
    assert set(ALLOWED) - naming == set(), "an allow-list entry no longer names it: drop it from ALLOWED"


def test_the_paths_of_a_run_folder_and_its_lock_beside_it(tmp_path):
    from bench.lock import lock_path_for_run

    f = RunFolder(str(tmp_path / "E" / "ppo" / "seed3"))
    rd = tmp_path / "E" / "ppo" / "seed3"
    assert (f.path, f.manifest_path, f.eval_csv, f.model, f.vecnormalize, f.checkpoint_model, f.test_episodes) == (
        rd, rd / "manifest.json", rd / "eval.csv", rd / "model.zip", rd / "vecnormalize.pkl",
        rd / "checkpoints" / "model.zip", rd / "test_episodes.csv")
    assert f.lock == lock_path_for_run(rd) == tmp_path / "E" / "ppo" / ".seed3.lock"


def test_read_manifest_one_error_for_missing_unreadable_and_non_object(tmp_path):
    with pytest.raises(ManifestError, match=r"^unreadable manifest.json \(\[Errno 2\] No such file") as exc:
        RunFolder(tmp_path / "nothing").read_manifest()
    assert isinstance(exc.value.cause, FileNotFoundError) and isinstance(exc.value, ValueError)
    with pytest.raises(ManifestError) as exc:
        RunFolder(_manifest(tmp_path, '{"status": ', "trunc")).read_manifest()
    assert str(exc.value) == "unreadable manifest.json (Expecting value: line 1 column 12 (char 11))"
    with pytest.raises(ManifestError) as exc:
        RunFolder(_manifest(tmp_path, [1, 2], "list")).read_manifest()
    assert str(exc.value) == "manifest.json is not a JSON object (it holds list)" and exc.value.cause is None
    assert RunFolder(_manifest(tmp_path, {"status": "complete"}, "ok")).read_manifest() == {"status": "complete"}


@pytest.mark.parametrize("manifest, budget, alive, status, error", [
    ({"status": "complete", "steps_done": 512, "timesteps": 500}, 512, False, "done", None),
    ({"status": "complete", "steps_done": 512}, 1024, False, "interrupted", None),  # a larger budget: extend
    ({"status": "running", "steps_done": 256}, 512, True, "running", None),
    ({"status": "running", "steps_done": 256}, 512, False, "interrupted", None),
    ({"status": "interrupted", "steps_done": 256, "error": "KeyboardInterrupt()"}, 512, True, "interrupted",
     "KeyboardInterrupt()"),
    ({"status": "failed", "error": "diverged: nan"}, 512, False, "failed", "diverged: nan"),
    ({"status": "stopped", "steps_done": 512}, 512, False, "failed", "status stopped"),
    ({"steps_done": 512}, 512, False, "failed", "unreadable manifest ('status')"),
    ('{"status": ', 512, False, "failed", "unreadable manifest (Expecting value: line 1 column 12 (char 11))"),
    ([1], 512, False, "failed", "unreadable manifest (manifest.json is not a JSON object (it holds list))"),
])
def test_state_as_a_grid_reads_it(tmp_path, manifest, budget, alive, status, error):
    from bench.grid.state import cell_state

    rd = _manifest(tmp_path, manifest)
    state = RunFolder(rd).state(budget, driver_alive=alive)
    assert (state.status, state.error, state.checkpoint) == (status, error, False)
    assert cell_state(rd, budget, alive) == state


def test_state_without_a_manifest_left_or_failed(tmp_path):
    assert (RunFolder(tmp_path / "absent").state(1).status, RunFolder(tmp_path / "absent").state(1).error) == (
        "left", None)
    (tmp_path / "empty").mkdir()
    assert RunFolder(tmp_path / "empty").state(1).status == "left"
    (tmp_path / "broken" / "checkpoints").mkdir(parents=True)
    (tmp_path / "broken" / "checkpoints" / "model.zip").write_bytes(b"zip")
    s = RunFolder(tmp_path / "broken").state(1)
    assert (s.status, s.error, s.checkpoint) == ("failed", "no manifest.json", True)


def test_exists_error_says_what_each_flag_would_do(tmp_path):
    force = "force to delete it and start again from step 0"
    rd = _manifest(tmp_path, {"status": "complete", "steps_done": 512, "timesteps": 512})
    assert str(RunFolder(rd).exists_error()) == (
        f"run folder '{rd}' already exists (status complete, 512/512 steps); pass resume with a larger "
        f"timesteps to extend it, or {force}")
    rd = _manifest(tmp_path, {"status": "interrupted", "steps_done": 256, "timesteps": 512, "checkpoint_steps": 256},
                   "ck")
    (rd / "checkpoints").mkdir()
    (rd / "checkpoints" / "model.zip").write_bytes(b"zip")
    assert str(RunFolder(rd).exists_error()) == (
        f"run folder '{rd}' already exists (status interrupted, 256/512 steps); pass resume to continue it "
        f"from its checkpoint at 256 steps, or {force}")
    rd = _manifest(tmp_path, {"status": "running", "steps_done": 0, "timesteps": 512}, "early")
    assert str(RunFolder(rd).exists_error()) == (
        f"run folder '{rd}' already exists (status running, 0/512 steps); it has no checkpoint yet, so "
        f"resume cannot continue it; pass {force}")
    for name, text in (("trunc", "{"), ("list", "[]")):
        rd = _manifest(tmp_path, text, name)
        assert str(RunFolder(rd).exists_error()) == (
            f"run folder '{rd}' already exists (unreadable manifest); pass {force} (resume needs a readable "
            f"manifest)")


def test_check_new_refuses_an_existing_folder_without_resume_or_force(tmp_path):
    rd = _manifest(tmp_path, {"status": "complete", "steps_done": 1, "timesteps": 1})
    with pytest.raises(UserError, match="already exists"):
        RunFolder(rd).check_new(resume=False, force=False)
    RunFolder(rd).check_new(resume=True, force=False)
    RunFolder(rd).check_new(resume=False, force=True)
    (tmp_path / "empty").mkdir()
    RunFolder(tmp_path / "empty").check_new(resume=False, force=False)  # an empty folder is no run


def test_changed_hyperparams_compares_what_the_manifest_records():
    assert changed_hyperparams({"net": (64, 64), "lr": 3e-4}, {"net": [64, 64], "lr": 3e-4}) == []
    assert changed_hyperparams({"n_steps": 64, "gamma": 0.99}, {"n_steps": 32, "gamma": 0.98, "extra": None}) == [
        "gamma", "n_steps"]
    assert changed_hyperparams({}, {"a": 1}) == ["a"]


def test_the_callers_keep_their_wording_for_a_bad_manifest(tmp_path):
    from bench.config import RunSpec
    from bench.evaluate import read_manifest
    from bench.registry import get_algo
    from bench.report.data import _read_manifest
    from bench.train_checks import _prepare_run_dir

    trunc, lst = _manifest(tmp_path, '{"status": ', "trunc"), _manifest(tmp_path, "[]", "list")
    with pytest.raises(ValueError, match=r"^unreadable manifest.json \(Expecting value: line 1 column 12 \(char 11\)\)$"):
        read_manifest(trunc)
    with pytest.raises(ValueError, match=r"^manifest.json is not a JSON object \(it holds list\)$"):
        read_manifest(lst)
    assert _read_manifest(trunc) == (None, "unreadable manifest.json (JSONDecodeError: Expecting value: line 1 "
                                           "column 12 (char 11))")
    assert _read_manifest(lst) == (None, "unreadable manifest.json (not a JSON object)")
    assert _read_manifest(tmp_path / "absent") == (None, "no manifest.json")
    spec = RunSpec(env="Pendulum-v1", algo="ppo", resume=True, out=tmp_path)
    for rd, why in ((trunc, "Expecting value: line 1 column 12 (char 11)"), (lst, "not a JSON object")):
        with pytest.raises(UserError) as exc:
            _prepare_run_dir(rd, spec, get_algo("ppo"), {"n_envs": 1})  # resolved hyperparameters always hold n_envs
        assert str(exc.value) == f"cannot resume: {rd / 'manifest.json'} is unreadable ({why}); use force"


def _tree(root: Path) -> None:
    for rel in ("E/ppo/seed0/manifest.json", "E/ppo/seed0/checkpoints/manifest.json", "E/ppo/seed1/eval.csv",
                "E/ppo/tune-s/trial0/seed0/manifest.json", "F/sac/seed4/manifest.json"):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("{}")
    (root / "E" / "ppo" / "seed2").mkdir()


def test_find_runs_folders_with_a_manifest_outside_checkpoints_and_tuning(tmp_path):
    _tree(tmp_path)
    assert find_runs(tmp_path) == [tmp_path / "E/ppo/seed0", tmp_path / "F/sac/seed4"]
    assert find_runs(tmp_path / "E/ppo/seed0") == [tmp_path / "E/ppo/seed0"]
    assert find_runs(tmp_path / "E/ppo/tune-s") == [tmp_path / "E/ppo/tune-s/trial0/seed0"]
    with pytest.raises(UserError, match=r"^runs folder '.*nope' does not exist; point it at a folder of run"):
        find_runs(tmp_path / "nope")


def test_candidate_runs_also_lists_broken_seed_folders_and_counts_tuning(tmp_path):
    _tree(tmp_path)
    assert candidate_runs(tmp_path) == ([tmp_path / "E/ppo/seed0", tmp_path / "E/ppo/seed1", tmp_path / "E/ppo/seed2",
                                         tmp_path / "F/sac/seed4"], 1)


# ---------------------------------------------------------------- the exists / resume / force rule
def _want(**changes):
    from bench.runfolder import Wanted

    return Wanted(**{"env": "E", "algo": "ppo", "seed": 0, "timesteps": 100, "target": 128,
                     "hyperparams": {"gamma": 0.99}, **changes})


def _run(tmp_path, checkpoint=False, **fields):
    m = {"env": "E", "algo": "ppo", "seed": 0, "status": "complete", "steps_done": 128,
         "hyperparams": {"gamma": 0.99}, "checkpoint_freq": 64, "checkpoint_minutes": 5, **fields}
    rd = _manifest(tmp_path, {k: v for k, v in m.items() if v is not None})
    if checkpoint:
        (rd / "checkpoints").mkdir()
        (rd / "checkpoints" / "model.zip").write_text("x")
    return rd


R = "refused"
# (the folder, what is wanted) -> the action under restart="never" (bench train --resume),
# "unfinished" (bench grid) and "any" (bench tune's final runs)
DECIDE = [
    ("complete at the budget", {}, {}, ("done", "done", "done")),
    ("interrupted, checkpoint", {"status": "interrupted", "steps_done": 64, "checkpoint": True}, {},
     ("resume", "resume", "resume")),
    ("complete below the budget, checkpoint", {"steps_done": 64, "checkpoint": True}, {},
     ("resume", "resume", "resume")),
    ("failed, no checkpoint", {"status": "failed", "steps_done": 64}, {}, (R, "restart", "restart")),
    ("no hyperparameters recorded", {"status": "failed", "hyperparams": None, "checkpoint": True}, {},
     (R, "restart", "restart")),
    ("complete below the budget, no checkpoint", {"steps_done": 64}, {}, (R, R, "restart")),
    ("beyond the budget", {"steps_done": 256}, {}, (R, R, "restart")),
    ("other hyperparameters", {}, {"hyperparams": {"gamma": 0.9}}, (R, R, "restart")),
    ("other seed", {}, {"seed": 1}, (R, R, "restart")),
    ("other backend", {"backend": "sbx"}, {}, (R, R, "restart")),
]


@pytest.mark.parametrize("case, fields, want, actions", DECIDE, ids=[c[0] for c in DECIDE])
def test_decide_one_rule_three_restart_policies(tmp_path, case, fields, want, actions):
    from bench.runfolder import RESTART, Refusal

    fields = dict(fields)
    rd = _run(tmp_path, checkpoint=fields.pop("checkpoint", False), **fields)
    for policy, expected in zip(RESTART, actions):
        if expected == R:
            with pytest.raises(Refusal, match=rf"^cannot resume '{rd}'"):
                RunFolder(rd).decide(_want(**want), resume=True, restart=policy)
        else:
            decision = RunFolder(rd).decide(_want(**want), resume=True, restart=policy)
            assert decision.action == expected, (case, policy)
            assert (decision.manifest is not None) == (expected in ("done", "resume"))


def test_decide_nothing_there_force_and_neither_flag(tmp_path):
    assert RunFolder(tmp_path / "absent").decide(_want()).action == "new"
    rd = _run(tmp_path, steps_done=256)
    assert RunFolder(rd).decide(_want(), force=True).action == "restart"
    with pytest.raises(UserError, match=r"already exists \(status complete, 256/None steps\); pass resume"):
        RunFolder(rd).decide(_want(), restart="any")  # neither flag: the exists error, whatever the policy


def test_decide_refusals_word_what_train_always_said(tmp_path):
    from bench.runfolder import Refusal

    def why(rd, **want):
        with pytest.raises(Refusal) as exc:
            RunFolder(rd).decide(_want(**want), resume=True)
        return str(exc.value).removeprefix(f"cannot resume '{rd}'")

    rd = _run(tmp_path, steps_done=64, status="failed")
    assert why(rd, seed=1) == ": it was run with seed=0, not 1"
    assert why(rd, backend="sbx") == ": it was trained with backend sb3, not sbx; pass backend sb3 to continue it"
    assert why(rd, hyperparams={"gamma": 0.9}) == (": hyperparameter 'gamma' was 0.99, now 0.9; resume with the "
                                                   "same settings or use force")
    assert why(rd) == (": it stopped (failed) at 64 steps before its first checkpoint (taken every 64 steps and "
                       "every 5 min); force starts it again from step 0")
    assert why(rd, target=32, timesteps=30) == " to 30 steps: it already has 64; pass timesteps >= 64"
    (tmp_path / "bare").mkdir()
    (tmp_path / "bare" / "eval.csv").write_text("")
    with pytest.raises(Refusal) as exc:
        RunFolder(tmp_path / "bare").decide(_want(), resume=True)
    assert str(exc.value) == f"cannot resume: '{tmp_path / 'bare'}' has no manifest.json; use force to start it again"
    assert exc.value.unfinished and RunFolder(tmp_path / "bare").decide(_want(), resume=True,
                                                                        restart="unfinished").action == "restart"
    with pytest.raises(ValueError, match="restart must be one of"):
        RunFolder(rd).decide(_want(), resume=True, restart="sometimes")
