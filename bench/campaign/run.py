"""Running a campaign: its steps in order, each through its own command, and the state that makes a
rerun skip what is finished.

The state is one JSON file per campaign and root, ``<root>/campaign-<name>.json`` (written
atomically, :func:`bench.io.atomic_write_json`), with one record per finished step: the argv it ran,
its outputs, the git commit, when, and a sequence number.  A step is

* ``done``: it has a record, its argv is the one the file gives now, its outputs exist, and no
  earlier step finished after it;
* ``stale``: it has a record but one of those fails (the record says which);
* ``left``: it never finished (a grid step interrupted half-way resumes its cells, as ``bench grid``
  does).

A code change alone does not make a step stale (the commit is recorded and shown; ``bench grid``
checks each cell's hyperparameters itself); ``--only STEP`` reruns a step, ``--from STEP`` it and
every step after it.  Hand-written: no workflow library fits a list of in-process ``bench`` commands.
"""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Callable

from bench.campaign.kinds import command_line, outputs
from bench.campaign.spec import Campaign, Step
from bench.errors import CommandFailed, UserError

STATE_SCHEMA = 1


def state_path(root: Path, campaign: Campaign) -> Path:
    return Path(root) / f"campaign-{campaign.name}.json"


def read_state(path: Path) -> dict:
    """The recorded state (a fresh one when there is none); an unreadable file is an error, never
    replaced by a fresh state."""
    from bench.io import read_json

    if not path.exists():
        return {"schema": STATE_SCHEMA, "seq": 0, "steps": {}}
    try:
        state = read_json(path)
        if not isinstance(state.get("steps"), dict):
            raise ValueError("no steps")
    except (ValueError, OSError, AttributeError) as exc:
        raise UserError(f"campaign state '{path}' is unreadable ({exc}); move it away to start the campaign "
                        f"afresh in this root") from None
    return state


def step_status(state: dict, plan: list[tuple[Step, list[str]]], index: int, outs: list[Path]) -> tuple[str, str]:
    """(``done`` | ``stale`` | ``left``, why) of ``plan[index]``."""
    step, argv = plan[index]
    rec = state["steps"].get(step.name)
    if rec is None:
        if outs and all(p.exists() for p in outs):
            return "left", "its outputs exist, but this root has no record of the step"
        return "left", "not run yet"
    if rec.get("argv") != argv:
        was = shlex.join(command_line(rec.get("kind", step.kind), rec.get("argv", [])))
        return "stale", f"its settings changed since it ran (was: {was})"
    missing = [p for p in outs if not p.exists()]
    if missing:
        return "stale", f"its output {missing[0]} is missing"
    later = [s.name for s, _ in plan[:index] if state["steps"].get(s.name, {}).get("seq", -1) > rec.get("seq", 0)]
    if later:
        return "stale", f"step {later[0]}, before it, ran again after it"
    return "done", f"finished {rec.get('finished')} at commit {str(rec.get('git_commit'))[:12]}"


def plan_of(campaign: Campaign, parser, root: Path, parse: Callable) -> list[tuple[Step, list[str], list[Path]]]:
    """Every step with its argv and outputs, each argv parsed by its command (``parse``): the checks
    before anything runs."""
    return [(s, argv, outputs(s, parse(s, argv))) for s, argv in campaign.commands(parser, root)]


def status_lines(campaign: Campaign, parser, root: Path, parse: Callable) -> list[str]:
    plan = plan_of(campaign, parser, root, parse)
    state = read_state(state_path(root, campaign))
    width = max(len(s.name) for s, *_ in plan)
    lines = []
    for i, (step, _argv, outs) in enumerate(plan):
        status, why = step_status(state, [(s, a) for s, a, _o in plan], i, outs)
        lines.append(f"{step.name:<{width}}  {status:<5}  {why}")
    return lines


def show_lines(campaign: Campaign, parser, root: Path, parse: Callable) -> list[str]:
    """The steps as the commands they run (``bench ...``, ``python -m bench...``, ``python scripts/...``,
    ``cp -a``), each after a comment line naming it."""
    lines = [f"# campaign {campaign.name}: {campaign.description}".rstrip(": ")]
    for step, argv, _outs in plan_of(campaign, parser, root, parse):
        lines += [f"# step {step.name} ({step.kind})", shlex.join(command_line(step.kind, argv))]
    return lines


def run_campaign(campaign: Campaign, parser, root: Path, parse: Callable, *, start: str | None = None,
                 only: str | None = None, extra: Callable[[Step], list[str]] = lambda step: [],
                 say: Callable[[str], None] = print) -> int:
    """Run the steps not done (``only``: that step, ``start``: it and every later one, done or not),
    each as ``parse(step, argv + extra(step)).func(...)``; stop at the first that fails."""
    from bench.io import atomic_write_json
    from bench.lock import exclusive
    from bench.provenance import git_commit, now_iso

    if start is not None and only is not None:
        raise UserError("start and only exclude each other: only runs one step, start it and every later one",
                        settings=["start", "only"])
    plan = plan_of(campaign, parser, root, parse)
    chosen = {s.name for s in campaign.select(only or start)} if (only or start) else set()
    if start is not None:
        first = min(i for i, (s, *_x) in enumerate(plan) if s.name in chosen)
        chosen = {s.name for s, *_x in plan[first:]}
    path = state_path(root, campaign)
    state = read_state(path)
    with exclusive(Path(root) / f".campaign-{campaign.name}.lock", str(root), setting="root"):
        state = read_state(path)  # another driver may have finished steps while this one waited
        ran = 0
        for i, (step, argv, outs) in enumerate(plan):
            if chosen and step.name not in chosen:
                continue
            status, why = step_status(state, [(s, a) for s, a, _o in plan], i, outs)
            if not chosen and status == "done":
                say(f"campaign {campaign.name}: step {step.name}: done, skipped ({why})")
                continue
            say(f"campaign {campaign.name}: step {step.name} ({status}): {shlex.join(command_line(step.kind, argv))}")
            started = now_iso()
            try:
                args = parse(step, argv + extra(step))
                rc = int(args.func(args) or 0)
            except UserError as exc:
                raise UserError(f"campaign {campaign.name}, step '{step.name}': {exc}") from None
            if rc != 0:
                raise CommandFailed(f"campaign {campaign.name}: step {step.name} ended with exit status {rc}; "
                                    f"fix what it says above and rerun `bench campaign run {campaign.name}` "
                                    f"(finished steps are skipped)")
            state["seq"] = int(state.get("seq", 0)) + 1
            state["steps"][step.name] = {"kind": step.kind, "argv": argv, "outputs": [str(p) for p in outs],
                                         "git_commit": git_commit(), "started": started, "finished": now_iso(),
                                         "seq": state["seq"]}
            atomic_write_json(path, {**state, "campaign": campaign.name, "source": _source(campaign)})
            ran += 1
    say(f"campaign {campaign.name}: {ran} step{'s' if ran != 1 else ''} run, state in {path}")
    return 0


def _source(campaign: Campaign) -> str:
    from bench.paths import shown_path

    return shown_path(campaign.source) if campaign.source else ""
