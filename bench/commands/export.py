"""``bench export --run RUN --format zoo|hub --out DIR``: a finished run folder in rl-zoo3's layout,
or as the Hugging Face Hub repository SB3's push_to_hub uploads, each with a model card."""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.errors import UserError

DESCRIPTION = """\
Write a finished run folder (<env>/<algo>/seed<k>/) for SB3's ecosystem.

--format zoo: as rl-zoo3 writes its logs, so that `python -m rl_zoo3.enjoy --algo ALGO --env ENV
-f DIR --exp-id N` plays it and rl-zoo3's push_to_hub can publish it: DIR/<algo>/<env>_<N>/<env>.zip,
<env>/config.yml (the hyperparameters as a zoo entry), <env>/args.yml, <env>/vecnormalize.pkl, and
README.md, a model card (env, algo, budget, evaluation with its interval, hyperparameters with their
sources, commit).

--format hub: DIR is the folder huggingface_hub's upload_folder publishes, laid out as SB3's
push_to_hub does (<algo>-<env>.zip, config.json, config.yml, vec_normalize.pkl, results.json,
replay.mp4 when bench record wrote a clip, README.md with the model-index metadata); the metric is
the mean +/- std of the run's test episodes (test_episodes.csv). Nothing is uploaded.
"""


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("export", help="a run folder in rl-zoo3's layout or as a Hugging Face Hub repository, "
                                      "with a model card", description=DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, nargs="?", metavar="RUN", help="a finished run folder <env>/<algo>/seed<k>/")
    p.add_argument("--run", type=Path, dest="run_flag", metavar="RUN", help="the run folder, as a flag")
    p.add_argument("--format", choices=["zoo", "hub"], default="zoo",
                   help="zoo: rl-zoo3's log layout (default); hub: a Hugging Face Hub repository folder")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="zoo: rl-zoo3 log folder (enjoy's -f), the export goes to DIR/<algo>/<env>_<N>/; "
                        "hub: the repository folder itself")
    p.add_argument("--exp-id", type=int, default=None, metavar="N", help="zoo: rl-zoo3 experiment id N (default 1)")
    p.add_argument("--force", action="store_true", help="hub: replace a non-empty --out")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    if args.run is not None and args.run_flag is not None and args.run != args.run_flag:
        raise UserError(f"two run folders given ('{args.run}' and --run '{args.run_flag}'); pass one")
    folder = args.run if args.run is not None else args.run_flag
    if folder is None:
        raise UserError("no run folder; pass --run RUN (a finished run folder <env>/<algo>/seed<k>/)")
    if args.format == "hub":
        if args.exp_id is not None:
            raise UserError("--exp-id is rl-zoo3's experiment id, for --format zoo; a hub export is --out itself")
        from bench.hub import export_hub

        target = export_hub(folder, args.out, force=args.force)
    else:
        if args.force:
            raise UserError("--force replaces a hub export (--format hub); a zoo export takes another --exp-id")
        from bench.export import export_zoo

        target = export_zoo(folder, args.out, 1 if args.exp_id is None else args.exp_id)
    print(f"exported {folder} -> {target}")
    return 0
