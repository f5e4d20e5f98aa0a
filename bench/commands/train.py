"""``bench train``: train one or several seeds of (algo, env) into run folders."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub) -> argparse.ArgumentParser:
    from bench.backend import add_argument as add_backend_argument
    from bench.commands.flags import add_flag
    from bench.config import available_presets
    from bench.track import add_arguments as add_tracking_arguments

    p = sub.add_parser(
        "train", help="train an algorithm on an environment into run folders",
        description="Train ALGO on ENV. Each seed writes <out>/<env>/<algo>/seed<k>/ with a manifest, "
                    "the evaluation curve (eval.csv), SB3's monitor.csv, the final model and checkpoints.")
    p.add_argument("--algo", required=True, help="algorithm name (see `bench list`)")
    p.add_argument("--env", required=True, help="environment id (see `bench list`; any Gymnasium id works)")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    seeds.add_argument("--seeds", help="several seeds, e.g. 0-4 or 0,2,5 (run --workers at a time)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes for --seeds (1 torch thread each)")
    p.add_argument("--timesteps", type=int, default=None,
                   help="training budget in environment steps (default: n_timesteps of an rl-zoo3 --hyperparams file)")
    p.add_argument("--preset", default="tuned",
                   help=f"hyperparameter preset: {', '.join(available_presets())} (default tuned; see `bench list`)")
    p.add_argument("--hyperparams", type=Path, default=None, metavar="FILE",
                   help="YAML file of hyperparameters overriding the preset (e.g. a `bench tune` best file, or an "
                        "rl-zoo3 hyperparams/<algo>.yml: the env's entry)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one hyperparameter (repeatable), e.g. --set learning_rate=1e-3")
    p.add_argument("--out", type=Path, default=None,
                   help="root of the run folders (default $BENCH_HOME/results, or runs/results)")
    p.add_argument("--eval-freq", type=int, default=None, help="steps between evaluations (0: none; default per env)")
    p.add_argument("--eval-episodes", type=int, default=None, help="episodes per evaluation (default per env)")
    p.add_argument("--checkpoint-freq", type=int, default=None,
                   help="steps between checkpoints (default: eval freq; 0: only on the clock and at the end)")
    p.add_argument("--checkpoint-minutes", type=float, default=5.0,
                   help="also checkpoint every this many minutes of wall clock (default 5; 0: off)")
    p.add_argument("--tensorboard", action="store_true",
                   help="SB3 writes TensorBoard event files into <run>/tensorboard (needs `pip install tensorboard`)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run or extend it to --timesteps")
    p.add_argument("--force", action="store_true", help="delete an existing run folder and start again")
    add_flag(p, "--quiet", action="store_true", help="no progress bar")
    p.add_argument("--threads", type=int, default=1, help="torch threads for a single run (default 1)")
    add_backend_argument(p)
    add_tracking_arguments(p)
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from bench.config import RunSpec, default_results, parse_set
    from bench.errors import CommandFailed, UserError
    from bench.grid.pool import parse_seeds, train_many
    from bench.train import train

    if args.resume and args.force:
        raise UserError("--resume and --force exclude each other: --resume continues a run, --force deletes it")
    from bench.zoo import default_budget

    timesteps = args.timesteps if args.timesteps is not None else default_budget(args.hyperparams, args.env)
    spec = RunSpec(env=args.env, algo=args.algo.lower(), seed=args.seed, timesteps=timesteps,
                   preset=args.preset, hyperparams_file=args.hyperparams, overrides=parse_set(args.set),
                   out=args.out or default_results(), eval_freq=args.eval_freq, eval_episodes=args.eval_episodes,
                   checkpoint_freq=args.checkpoint_freq, checkpoint_minutes=args.checkpoint_minutes,
                   tensorboard=args.tensorboard, resume=args.resume, force=args.force,
                   progress=not args.quiet, torch_threads=args.threads,
                   track=args.track, tracking_uri=args.tracking_uri, backend=args.backend)
    if args.seeds is None:
        result = train(spec)
        _summary([(spec.seed, str(result.run_dir), result.manifest, None)], result.evals)
        return 0
    results = train_many(spec, parse_seeds(args.seeds), args.workers)
    _summary(results, None)
    reasons = [f"seed {seed}: {err[len('error: '):]}" for seed, _d, _m, err in sorted(results, key=lambda r: r[0])
               if err and err.startswith("error: ")]
    if reasons:  # a full disk, bad input found late: the workers' own one-line reasons, exit 1
        raise CommandFailed("; ".join(reasons))
    return 1 if any(err for *_x, err in results) else 0


def _summary(results, evals) -> None:
    for seed, run_dir, manifest, err in results:
        if err:
            print(f"seed {seed}: FAILED {err}")
            continue
        last = ""
        if evals is not None and len(evals):
            final = evals[evals["timesteps"] == evals["timesteps"].max()]["return"]
            last = f", final eval {final.mean():.1f} +- {final.std(ddof=0):.1f} ({len(final)} episodes)"
        sps = manifest.get("steps_per_s")
        print(f"seed {seed}: {manifest['status']}, {manifest['steps_done']} steps, "
              f"{manifest['wall_time_s']:.1f} s ({sps} steps/s){last} -> {run_dir}")
