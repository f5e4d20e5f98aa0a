"""``bench campaign``: run a study as data (a campaign file: bench commands, bench modules, scripts and
copies as steps), resumable.

``run NAME`` runs the steps not done yet, each through its own command's parser and function;
``status NAME`` says done / stale / left per step; ``show NAME`` prints the steps as the ``bench``
commands they run; ``list`` the shipped campaigns.  Outputs go under ``--root`` (default
``runs/campaign/<name>/`` under $BENCH_HOME or the current folder); ``--root .`` from the repository
root is the committed layout.  See :mod:`bench.campaign`.
"""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "campaign", help="run a study (a campaign file: bench commands, bench modules, scripts, copies) as one "
                         "resumable command",
        description="A campaign is a study as data: an ordered list of bench grid / evaluate / report / tune / cto "
                    "steps, python -m bench.<...> modules, scripts under scripts/ and copies of grid folders "
                    "(bench/campaigns/<name>.yaml, or a YAML file). Its paths are the committed layout, put "
                    "under --root (default runs/campaign/<name>/; --root . writes the committed layout).")
    p.setting_flags = {"root": "--root", "start": "--from", "only": "--only"}  # bench.campaign's settings
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    actions.required = True
    runner = actions.add_parser("run", help="run the steps not done yet (a rerun skips finished steps)",
                                description="Run a campaign's steps in order, skipping those done (bench "
                                            "campaign status); a grid step interrupted half-way resumes its cells.")
    status = actions.add_parser("status", help="one line per step: done, stale (and why) or left")
    show = actions.add_parser("show", help="print the steps as the bench commands they run")
    listing = actions.add_parser("list", help="the shipped campaigns")
    for q in (runner, status, show):
        q.add_argument("name", metavar="NAME", help="a shipped campaign (bench campaign list) or a campaign YAML file")
        q.add_argument("--root", type=Path, default=None, metavar="DIR",
                       help="where the campaign's paths go (default runs/campaign/<name>; . = the repository's)")
        q.setting_flags = p.setting_flags
    order = runner.add_mutually_exclusive_group()
    order.add_argument("--from", dest="start", default=None, metavar="STEP",
                       help="run this step and every later one, done or not")
    order.add_argument("--only", default=None, metavar="STEP", help="run only this step, done or not")
    runner.add_argument("--allow-dirty", action="store_true",
                        help="let grid steps run from a tree with uncommitted changes (bench grid --allow-dirty)")
    runner.add_argument("--quiet", action="store_true", help="no progress display in the steps")
    for q in (runner, status, show, listing):
        q.set_defaults(func=run)
    return p


def step_parser(campaign: str, root: Path = Path(".")):
    """``(parser, parse)``: the bench parser, and ``parse(step, argv)`` -> the step command's arguments,
    checked as the command checks them before it writes (a grid step's grid resolved with its flags);
    a bad value is one error line naming the step (never argparse's exit).  A module, script or copy
    step's arguments are :func:`bench.campaign.kinds.prepare`'s."""
    from bench.campaign.kinds import OTHER_KINDS, prepare
    from bench.campaign.spec import rooted
    from bench.cli import build_parser, check_budgets
    from bench.commands.grid import resolve_grid
    from bench.errors import UserError

    parser = build_parser()

    def parse(step, argv):
        at = f"campaign {campaign}, step '{step.name}'"
        if step.kind in OTHER_KINDS:
            return prepare(step, argv, root, lambda r, p: rooted(r, p, step))

        def error(message):
            raise UserError(f"{at}: `bench {shlex.join(argv)}` does not parse ({message}); fix the step's "
                            f"settings in the campaign file")

        for p in (parser, parser.commands[step.kind]):
            p.error = error
        args = parser.parse_args(argv)
        try:
            check_budgets(args)
            if step.kind == "grid":
                resolve_grid(args)
        except UserError as exc:
            raise UserError(f"{at}: {exc}") from None
        return args

    return parser, parse


def run(args) -> int:
    from bench.campaign.run import run_campaign, show_lines, status_lines
    from bench.campaign.spec import load_campaign, shipped_campaigns
    from bench.io import output_root

    if args.action == "list":
        print("Campaigns (bench campaign run NAME; bench campaign show NAME prints their commands):")
        for name in shipped_campaigns():
            c = load_campaign(name)
            print(f"  {name:<20} {len(c.steps):>2} steps  {c.description}")
        return 0
    campaign = load_campaign(args.name)
    root = args.root if args.root is not None else output_root() / "campaign" / campaign.name
    parser, parse = step_parser(campaign.name, root)
    if args.action == "status":
        print("\n".join(status_lines(campaign, parser, root, parse)))
        return 0
    if args.action == "show":
        print("\n".join(show_lines(campaign, parser, root, parse)))
        return 0

    def extra(step) -> list[str]:
        if step.kind not in parser.commands:  # a module, script or copy step takes no campaign switch
            return []
        return (["--allow-dirty"] if args.allow_dirty and step.kind == "grid" else []) + (
            ["--quiet"] if args.quiet else [])

    return run_campaign(campaign, parser, root, parse, start=args.start, only=args.only, extra=extra)
