"""``bench train``: train one or several seeds of (algo, env) into run folders."""

from __future__ import annotations

import argparse


def add_parser(sub) -> argparse.ArgumentParser:
    from bench.commands.flags import add_spec_flags
    from bench.config import PRESET_ALIASES, available_presets

    p = sub.add_parser(
        "train", help="train an algorithm on an environment into run folders",
        description="Train ALGO on ENV. Each seed writes <out>/<env>/<algo>/seed<k>/ with a manifest, "
                    "the evaluation curve (eval.csv), SB3's monitor.csv, the final model and checkpoints.")
    # every RunSpec field's flag (bench.config.RunSpec documents them), the defaults this command works out
    seeds = p.add_mutually_exclusive_group()
    add_spec_flags(p, ["algo", "env", "seed"], groups={"seed": seeds})
    seeds.add_argument("--seeds", help="several seeds, e.g. 0-4 or 0,2,5 (run --workers at a time)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes for --seeds (1 torch thread each)")
    add_spec_flags(p, defaults={"timesteps": None},  # the other fields
                   default_help={"timesteps": "default: n_timesteps of an rl-zoo3 {hyperparams_file} file"},
                   help={"preset": f"hyperparameter preset: {', '.join(available_presets())} (old names "
                                   f"{', '.join(f'{o} = {n}' for o, n in PRESET_ALIASES.items())}); "
                                   f"see `bench list`"})
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from bench.commands.flags import spec_from_args
    from bench.errors import CommandFailed, UserError
    from bench.grid.pool import parse_seeds, train_many
    from bench.train import train

    if args.resume and args.force:
        raise UserError("--resume and --force exclude each other: --resume continues a run, --force deletes it")
    from bench.zoo import default_budget

    timesteps = args.timesteps if args.timesteps is not None else default_budget(args.hyperparams, args.env)
    spec = spec_from_args(args, algo=args.algo.lower(), timesteps=timesteps)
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
