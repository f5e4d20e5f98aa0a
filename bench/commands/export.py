"""``bench export RUN --format zoo --out DIR``: a run folder in rl-zoo3's layout with a model card."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """\
Write a finished run folder (<env>/<algo>/seed<k>/) as rl-zoo3 writes its logs, so that
`python -m rl_zoo3.enjoy --algo ALGO --env ENV -f DIR --exp-id N` plays it and rl-zoo3's
push_to_hub can publish it: DIR/<algo>/<env>_<N>/<env>.zip, <env>/config.yml (the hyperparameters
as a zoo entry), <env>/args.yml, <env>/vecnormalize.pkl, and README.md, a model card (env, algo,
budget, evaluation with its interval, hyperparameters with their sources, commit).
"""


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("export", help="a run folder in rl-zoo3's layout (enjoy, push_to_hub) with a model card",
                       description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, metavar="RUN", help="a finished run folder <env>/<algo>/seed<k>/")
    p.add_argument("--format", choices=["zoo"], default="zoo", help="zoo: rl-zoo3's log layout (the only format)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="rl-zoo3 log folder (enjoy's -f); the export goes to DIR/<algo>/<env>_<N>/")
    p.add_argument("--exp-id", type=int, default=1, metavar="N", help="rl-zoo3 experiment id N (default 1)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from bench.export import export_zoo

    target = export_zoo(args.run, args.out, args.exp_id)
    print(f"exported {args.run} -> {target}")
    return 0
