"""A grid cell's action is the run folder's rule (bench.runfolder.RunFolder.decide, issue 29), the
one `bench train --resume` applies, with the grid's one difference: a run that never finished and
cannot be continued starts again from step 0.  The folders are written by hand (no training)."""

from __future__ import annotations

import json

import pytest

from bench.config import resolve_hyperparams
from bench.errors import UserError
from bench.grid.run import plan
from bench.grid.spec import from_dict

GRID = {"envs": ["Pendulum-v1"], "algos": ["ppo"], "seeds": [0], "timesteps": 128,
        "algo_overrides": {"ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1}},
        "eval": {"freq": 64, "episodes": 1}, "test_episodes": 1}


def _grid(**changes):
    return from_dict({**GRID, **changes}, name="t")


def _cell(out, status, steps, checkpoint=False, hyperparams=True, test_episodes=1):
    rd = out / "Pendulum-v1" / "ppo" / "seed0"
    rd.mkdir(parents=True)
    hp = resolve_hyperparams("ppo", "Pendulum-v1", "tuned", None, GRID["algo_overrides"]["ppo"])
    m = {"schema": 1, "env": "Pendulum-v1", "algo": "ppo", "seed": 0, "status": status, "timesteps": steps,
         "steps_done": steps, "checkpoint_steps": steps if checkpoint else 0, "checkpoint_freq": 64,
         "checkpoint_minutes": 5}
    if hyperparams:
        m["hyperparams"] = json.loads(json.dumps(hp, default=str))
    (rd / "manifest.json").write_text(json.dumps(m))
    if checkpoint:
        (rd / "checkpoints").mkdir()
        (rd / "checkpoints" / "model.zip").write_text("x")
    if test_episodes:
        (rd / "test_episodes.csv").write_text("episode\n" + "".join(f"{i}\n" for i in range(test_episodes)))
    return rd


@pytest.mark.parametrize("status, steps, checkpoint, hyperparams, action, flags", [
    ("complete", 128, False, True, "skip", None),                    # done at the budget: reused as it is
    ("interrupted", 64, True, True, "resume", (True, False)),        # from its checkpoint
    ("failed", 64, True, True, "resume", (True, False)),
    ("running", 64, True, True, "resume", (True, False)),            # nobody running it: interrupted
    ("complete", 64, True, True, "resume", (True, False)),           # a larger budget: extended
    ("failed", 64, False, True, "restart", (False, True)),           # never finished, no checkpoint
    ("interrupted", 0, False, True, "restart", (False, True)),
    ("failed", 0, True, False, "restart", (False, True)),            # a worker died before its manifest
])
def test_a_cells_action_is_the_run_folders_rule(tmp_path, status, steps, checkpoint, hyperparams, action, flags):
    _cell(tmp_path, status, steps, checkpoint, hyperparams)
    (cell,) = plan(_grid(), tmp_path)
    assert cell.action == action
    if flags is not None:  # what the worker's `bench train` is told (a skipped cell runs nothing)
        assert (cell.spec.resume, cell.spec.force) == flags


def test_no_folder_trains_and_force_retrains(tmp_path):
    (cell,) = plan(_grid(), tmp_path)
    assert (cell.action, cell.spec.resume, cell.spec.force) == ("train", False, False)
    _cell(tmp_path, "complete", 128)
    (cell,) = plan(_grid(), tmp_path, force=True)
    assert (cell.action, cell.spec.resume, cell.spec.force) == ("train", False, True)


def test_a_complete_cell_trained_beyond_the_budget_is_refused_as_train_refuses_it(tmp_path):
    """Before: counted as done, so a 256-step model stood in the tables as the 128-step cell."""
    _cell(tmp_path, "complete", 256, checkpoint=True)
    with pytest.raises(UserError) as exc:
        plan(_grid(), tmp_path)
    rd = tmp_path / "Pendulum-v1" / "ppo" / "seed0"
    assert str(exc.value) == f"cannot resume '{rd}' to 128 steps: it already has 256; pass timesteps >= 256"
    assert [c.action for c in plan(_grid(timesteps=256), tmp_path)] == ["skip"]


def test_an_interrupted_cell_beyond_the_budget_is_refused_before_anything_runs(tmp_path):
    """Before: planned as a resume, which train then refused inside the worker (a failed cell)."""
    _cell(tmp_path, "interrupted", 192, checkpoint=True)
    with pytest.raises(UserError, match=r"to 128 steps: it already has 192; pass timesteps >= 192$"):
        plan(_grid(), tmp_path)


def test_a_complete_cell_below_the_budget_without_a_checkpoint_is_kept(tmp_path):
    """A larger budget extends a complete run from its checkpoint; a run without one (committed run
    folders carry none) was deleted and retrained from step 0 before: now it is one line and kept."""
    rd = _cell(tmp_path, "complete", 128)
    with pytest.raises(UserError) as exc:
        plan(_grid(timesteps=256), tmp_path)
    assert str(exc.value) == (f"cannot resume '{rd}': it stopped (complete) at 128 steps before its first checkpoint "
                              f"(taken every 64 steps and every 5 min); force starts it again from step 0")
    assert [c.action for c in plan(_grid(timesteps=256), tmp_path, force=True)] == ["train"]


def test_status_reports_the_folders_the_rule_refuses(tmp_path):
    from bench.grid.run import status_lines

    _cell(tmp_path, "complete", 256, checkpoint=True)
    assert status_lines(_grid(), tmp_path)[-1] == "done 1, running 0, failed 0, left 0 of 1 cells; 128/128 steps"


class _Progress:
    def __init__(self):
        self.lines = []

    def line(self, text):
        self.lines.append(text)

    def finish(self, text, **kw):
        self.lines.append(text)


@pytest.mark.parametrize("status, steps, checkpoint, action, flags", [
    ("failed", 64, True, "resume", (True, False)),       # died after a checkpoint: from there
    ("failed", 64, False, "restart", (False, True)),     # before one: from step 0
    ("complete", 128, False, "evaluate", None),          # trained to the budget, its test episodes failed
])
def test_a_retry_is_the_rule_again_on_what_the_attempt_left(tmp_path, status, steps, checkpoint, action, flags):
    from bench.grid.run import handle_result

    (cell,) = plan(_grid(), tmp_path)
    _cell(tmp_path, status, steps, checkpoint)
    progress, failures, gm = _Progress(), {}, {"sessions": [{}]}
    again = handle_result(cell, False, "RuntimeError: boom", 1, progress, failures, gm)
    assert again.action == action and again.attempt == 2 and failures == {}
    if flags is not None:
        assert (again.spec.resume, again.spec.force) == flags
    assert progress.lines == ["Pendulum-v1 ppo seed0: FAILED (RuntimeError: boom); retry 1/1"]
    assert handle_result(again, False, "RuntimeError: boom", 1, progress, failures, gm) is None  # retries spent
    assert failures == {"Pendulum-v1/ppo/seed0": "RuntimeError: boom"}


def test_a_retry_the_rule_refuses_fails_the_cell_with_its_first_error(tmp_path):
    from bench.grid.run import handle_result

    (cell,) = plan(_grid(), tmp_path)
    _cell(tmp_path, "interrupted", 256, checkpoint=True)  # left with more steps than the budget
    failures = {}
    assert handle_result(cell, False, "RuntimeError: boom", 1, _Progress(), failures, {"sessions": [{}]}) is None
    assert failures == {"Pendulum-v1/ppo/seed0": "RuntimeError: boom"}


def test_the_finished_line_says_the_rate_is_the_last_sessions():
    """wall_time_s sums every session, steps_per_s is the last session's: a resumed cell's line said
    "trained in 12140.4 s, 1670 steps/s" for 10 M steps (824 steps/s over all sessions)."""
    from types import SimpleNamespace

    from bench.grid.run import Cell, finished_line

    cell = Cell(spec=SimpleNamespace(env="LaikagoJumpUp-v1", algo="ppo", seed=1), budget=10_002_432,
                state=None, action="resume")
    line = finished_line(cell, {"trained": True, "status": "complete", "steps_done": 10_002_432,
                                "wall_time_s": 12140.4, "steps_per_s": 1669.59, "test_episodes": 10})
    assert line == ("LaikagoJumpUp-v1 ppo seed1: complete 10002432 steps (trained in 12140.4 s, "
                    "last session 1670 steps/s), 10 test episodes")
