"""Time ``bench report`` on synthetic data: 6 algorithms x 5 environments x 10 seeds.

    nice python -m bench.report.perf                 # default reps (50000 / 2000)
    nice python -m bench.report.perf --reps 2000     # quicker
    bench report --synthetic --out runs/perf         # the same, through the CLI (hidden option)

Each run has 100 evaluations of 10 episodes (a 1M-step run evaluated every 10k
steps); the episodes table holds a height sweep (9 heights x 10 episodes per
seed) on every environment.  All five environments get a reference score, so
the aggregates run over 5 tasks.  Prints the time of each stage and the total.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

ENVS = {"Hopper-v5": (16.67, 3606.0), "HalfCheetah-v5": (-282.49, 9656.0), "Walker2d-v5": (1.77, 4718.0),
        "BipedalWalker-v3": (-102.82, 306.0), "LaikagoJumpUp-v0": (0.0, 1000.0)}
ALGOS = {"A2C": 0.25, "PPO": 0.6, "SAC": 0.9, "TD3": 0.85, "TRPO": 0.5, "VPG": 0.15}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--reps", type=int, default=50000)
    parser.add_argument("--fast-reps", type=int, default=2000)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--n-evals", type=int, default=100)
    parser.add_argument("--out", default=None, help="report folder (default: a temporary folder)")
    args = parser.parse_args(argv)

    from bench.report.build import compute_report, write_report
    from bench.report.synthetic import make_episodes, make_suite

    refs = {env: dict(random=lo, reference=hi, reference_source="synthetic", random_note="synthetic")
            for env, (lo, hi) in ENVS.items()}
    with tempfile.TemporaryDirectory() as tmp:
        runs = Path(tmp) / "results"
        t = time.perf_counter()
        make_suite(runs, ENVS, ALGOS, range(args.seeds), n_evals=args.n_evals, episodes_per_eval=10)
        episodes = Path(tmp) / "episodes.csv"
        make_episodes(episodes, list(ENVS), ALGOS, range(args.seeds))
        print(f"synthetic data: {len(ALGOS)} algos x {len(ENVS)} envs x {args.seeds} seeds, "
              f"{args.n_evals} evaluations x 10 episodes per run ({time.perf_counter() - t:.1f} s to write)")
        t0 = time.perf_counter()
        rep = compute_report(runs, episodes=episodes, references=refs, reps=args.reps, fast_reps=args.fast_reps)
        write_report(rep, args.out or Path(tmp) / "report")
        total = time.perf_counter() - t0
    for k, v in rep.timings.items():
        print(f"  {k:28s} {v:7.1f} s")
    print(f"report built in {total:.1f} s (reps {args.reps}, fast reps {min(args.fast_reps, args.reps)})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
