"""``bench evaluate``: test episodes of every final model under a folder -> tables."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub) -> argparse.ArgumentParser:
    from bench.commands.flags import add_flag
    from bench.config import default_results
    from bench.io import output_root

    p = sub.add_parser(
        "evaluate", help="run test episodes of trained models and write reward tables",
        description="Load every final model under --runs, run --episodes deterministic test episodes each "
                    "(episode i seeded 1000000+i for every model) and write episodes.csv, paper 001's "
                    "per-test table per env, an aggregate table (return, length, forward distance) and "
                    "the training budget, as CSV, Markdown and LaTeX. Bad run folders are skipped with "
                    "their reason (skipped.csv).")
    p.add_argument("--runs", type=Path, default=None,
                   help=f"folder of run folders (default: where bench train writes, {default_results()})")
    p.add_argument("--episodes", type=int, default=10, help="test episodes per model (default 10)")
    add_flag(p, "--report-dir", type=Path, default=None, metavar="DIR",
             help=f"tables folder (default: {output_root() / 'reports'}, where bench report looks)")
    p.add_argument("--sweep", default=None, metavar="PARAM=START:STOP:STEP",
                   help="evaluate at each value of a task parameter passed through reset(options=...), "
                        "e.g. height=0:0.4:0.05 (STOP included): --episodes per value; the parameter and "
                        "values are checked against the env's task parameters first")
    p.add_argument("--workers", type=int, default=1, help="evaluation processes, one torch thread each (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress display and no per-run lines")
    p.setting_flags = {"out": "--report-dir"}  # bench.evaluate's out (a library error names it) is the tables folder
    p.set_defaults(func=run)
    return p


def default_reports() -> Path:
    """Where ``bench evaluate`` writes and ``bench report`` looks unless told: ``output_root()/reports``."""
    from bench.io import output_root

    return output_root() / "reports"


def run(args) -> int:
    from bench.config import default_results
    from bench.evaluate import evaluate_runs
    from bench.tables import STD_COL, aggregate_table, budget_caption

    runs = args.runs if args.runs is not None else default_results()
    out = args.report_dir if args.report_dir is not None else default_reports()
    result = evaluate_runs(runs, args.episodes, out, sweep=args.sweep, progress=not args.quiet,
                           workers=args.workers)
    if len(result.episodes):
        print()
        print(aggregate_table(result.episodes).to_markdown(index=False, floatfmt=".1f"))
        print(f"\nmean and {STD_COL} over test episodes. {budget_caption(result.budget)}")
    print(f"\nwrote {len(result.files)} files to {out}/ ({len(result.skipped)} runs skipped"
          + (": see skipped.md" if result.skipped else "") + ")")
    return 0 if len(result.episodes) else 1
