"""``bench evaluate``: test episodes of every final model under a folder -> tables."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "evaluate", help="run test episodes of trained models and write reward tables",
        description="Load every final model under --runs, run --episodes deterministic test episodes each "
                    "(episode i seeded 1000000+i for every model) and write episodes.csv, seed 001's "
                    "per-test table per env and an aggregate table, as CSV, Markdown and LaTeX.")
    p.add_argument("--runs", type=Path, required=True, help="folder of run folders (e.g. results/)")
    p.add_argument("--episodes", type=int, default=10, help="test episodes per model (default 10)")
    p.add_argument("--out", type=Path, default=Path("reports"), help="output folder (default reports/)")
    p.add_argument("--sweep", default=None, metavar="PARAM=START:STOP:STEP",
                   help="evaluate at each value of a task parameter passed through reset(options=...), "
                        "e.g. height=0:0.4:0.05 (STOP included): --episodes per value")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from bench.evaluate import aggregate_table, evaluate_runs

    result = evaluate_runs(args.runs, args.episodes, args.out, sweep=args.sweep)
    if len(result.episodes):
        print()
        print(aggregate_table(result.episodes).to_markdown(index=False, floatfmt=".1f"))
    print(f"\nwrote {len(result.files)} files to {args.out}/ ({len(result.skipped)} runs skipped"
          + (": see skipped.md" if result.skipped else "") + ")")
    return 0 if len(result.episodes) else 1
