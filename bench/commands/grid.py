"""``bench grid``: every (env, algo, seed) of a small benchmark, then the test tables.

This is the suite's main job: it trains the grid into run folders (``--workers``
processes at a time, one torch thread each), evaluates every final model on the
same test seeds and prints the aggregate table.  Each cell is an ordinary
``bench train`` run folder, so a grid can also be split across machines by
running ``bench train`` for each cell and collecting the folders.
"""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_ALGOS = "vpg,trpo,ppo,a2c,sac,td3"


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "grid", help="train and evaluate an env x algo x seed grid (the main job)",
        description="Train every (env, algo, seed) into <out>/<env>/<algo>/seed<k>/, then run "
                    "`bench evaluate` on them and print the aggregate table.")
    p.add_argument("--envs", default="Hopper-v5", help="comma-separated env ids (default Hopper-v5)")
    p.add_argument("--algos", default=DEFAULT_ALGOS, help=f"comma-separated algorithms (default {DEFAULT_ALGOS})")
    p.add_argument("--seeds", default="0-1", help="seeds, e.g. 0-4 (default 0-1)")
    p.add_argument("--timesteps", type=int, default=20_000, help="budget per run (default 20000: minutes)")
    p.add_argument("--preset", default="tuned", help="hyperparameter preset (default tuned)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="hyperparameter override applied to every algorithm that has the key")
    p.add_argument("--workers", type=int, default=2, help="parallel training processes (default 2)")
    p.add_argument("--episodes", type=int, default=10, help="test episodes per model (default 10)")
    p.add_argument("--out", type=Path, default=Path("results/grid"), help="run folders (default results/grid)")
    p.add_argument("--report", type=Path, default=Path("reports/grid"), help="tables (default reports/grid)")
    p.add_argument("--eval-freq", type=int, default=None, help="steps between evaluations (default per env)")
    p.add_argument("--resume", action="store_true", help="resume or extend existing cells")
    p.add_argument("--force", action="store_true", help="overwrite existing cells")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from bench.config import RunSpec, algo_schema, parse_set
    from bench.evaluate import aggregate_table, evaluate_runs
    from bench.registry import get_algo, get_env
    from bench.train import parse_seeds, train_specs

    envs = [get_env(e.strip()).id for e in args.envs.split(",") if e.strip()]
    algos = [get_algo(a.strip()).name for a in args.algos.split(",") if a.strip()]
    seeds = parse_seeds(args.seeds)
    overrides = parse_set(args.set)
    specs = []
    for env in envs:
        for algo in algos:
            own = {k: v for k, v in overrides.items() if k in algo_schema(algo)}
            for seed in seeds:
                specs.append(RunSpec(env=env, algo=algo, seed=seed, timesteps=args.timesteps,
                                     preset=args.preset, overrides=own, out=args.out,
                                     eval_freq=args.eval_freq, resume=args.resume, force=args.force,
                                     progress=False))
    print(f"grid: {len(envs)} env(s) x {len(algos)} algo(s) x {len(seeds)} seed(s) = {len(specs)} runs of "
          f"{args.timesteps} steps, {args.workers} worker(s)", flush=True)
    results = train_specs(specs, args.workers)
    failed = [r for r in results if r[3]]
    out = evaluate_runs(args.out, args.episodes, args.report, progress=False)
    print()
    if len(out.episodes):
        print(aggregate_table(out.episodes).to_markdown(index=False, floatfmt=".1f"))
    print(f"\n{len(results) - len(failed)}/{len(results)} runs trained; tables in {args.report}/"
          + (f"; skipped {len(out.skipped)} (see {args.report}/skipped.md)" if out.skipped else ""))
    return 1 if failed else 0
