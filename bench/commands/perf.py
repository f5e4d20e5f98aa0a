"""``bench perf``: the suite's overhead over bare SB3, and multi-worker scaling."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("perf", help="measure overhead vs bare SB3 and 1-vs-W worker scaling",
                       description=__doc__ + " See bench/perf.py for exactly what is timed.")
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--algos", default="ppo,sac", help="algorithms for the overhead test (default ppo,sac)")
    p.add_argument("--steps", default="ppo=20000,sac=3000",
                   help="steps per algorithm, e.g. ppo=20000,sac=3000 (default)")
    p.add_argument("--repeats", type=int, default=2, help="alternating bare/bench pairs per algorithm")
    p.add_argument("--workers", type=int, default=2, help="W for the scaling test (default 2)")
    p.add_argument("--scaling-steps", type=int, default=20000, help="steps per seed in the scaling test")
    p.add_argument("--scaling-algo", default="ppo", help="algorithm of the scaling test (default ppo)")
    p.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    p.setting_flags = {"timesteps": "--timesteps"}  # check_budget's name for a --steps count, shown as before
    p.set_defaults(func=run)
    return p


def check(args) -> tuple[list[str], dict[str, int]]:
    """Every input checked before anything is measured: (algorithms, steps per algorithm).

    UserError for an unknown env or algorithm (or a pair the registry rules out), a malformed
    or non-positive ``--steps``, ``--repeats``/``--workers``/``--scaling-steps`` below 1, and an
    ``--out`` that cannot be written (a folder, or under a file or a read-only folder)."""
    from bench.config import check_budget
    from bench.errors import UserError
    from bench.io import ensure_writable_dir
    from bench.registry import get_algo, get_env

    env = get_env(args.env)
    algos = [get_algo(a.strip()).name for a in args.algos.split(",") if a.strip()]
    if not algos:
        raise UserError("--algos names no algorithm; e.g. --algos ppo,sac")
    for name in algos + [args.scaling_algo]:
        get_algo(name).check_env(env)
    try:
        steps = {get_algo(k.strip()).name: int(v) for k, v in (kv.split("=") for kv in args.steps.split(","))}
    except ValueError:
        raise UserError(f"--steps must look like ppo=20000,sac=3000, got '{args.steps}'") from None
    for algo, n in steps.items():
        if n < 1:
            raise UserError(f"--steps {algo}={n}: steps must be at least 1, e.g. {algo}=20000")
        check_budget("timesteps", n)
    for flag, value in (("--repeats", args.repeats), ("--workers", args.workers),
                        ("--scaling-steps", args.scaling_steps)):
        if value < 1:
            raise UserError(f"{flag} must be at least 1, got {value}"
                            + (" (1: no scaling test)" if flag == "--workers" else ""))
    if args.out is not None:
        if args.out.is_dir():
            raise UserError(f"--out '{args.out}' is a folder; name the JSON file to write, e.g. {args.out}/perf.json")
        ensure_writable_dir(args.out.parent)
    return algos, steps


def run(args) -> int:
    import json

    from bench.io import atomic_write_json
    from bench.perf import overhead, scaling
    from bench.provenance import host_info, now_iso, package_versions
    from bench.registry import get_algo

    algos, steps = check(args)
    results = {"started": now_iso(), "host": host_info(), "versions": package_versions(), "overhead": [],
               "scaling": None}
    for algo in algos:
        r = overhead(algo, args.env, steps.get(algo, 5000), args.repeats)
        results["overhead"].append(r)
        print(f"{algo} on {args.env}: bare SB3 {r['bare_sps']} steps/s, bench train {r['bench_sps']} steps/s, "
              f"ratio {r['ratio']}", flush=True)
    if args.workers > 1:
        s = scaling(get_algo(args.scaling_algo).name, args.env, args.scaling_steps, args.workers)
        results["scaling"] = s
        print(f"scaling ({args.scaling_algo}, {args.scaling_steps} steps/seed): 1 worker {s['seeds_per_hour_1']} seeds/h, "
              f"{args.workers} workers {s[f'seeds_per_hour_{args.workers}']} seeds/h, speedup {s['speedup']}")
    if args.out:
        atomic_write_json(args.out, results)
    else:
        print(json.dumps(results, indent=2))
    return 0
