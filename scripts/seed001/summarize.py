"""Seed 001's Table 2 from the committed campaign, beside the paper's (what reports/seed001/README.md quotes).

Reads what `bench grid --grid seed001` and `bench report` wrote (nothing is trained or evaluated
here) and writes reports/seed001/summary.md:

* Table 2 as seed 001 prints it (Test-1..Test-10 and the Mean row, each value the mean over seeds
  of test i, from the grid's ``test_rewards_BipedalWalker-v3.csv``) with the paper's Mean row;
* per algorithm: budget, seeds, each seed's mean test return, mean over seeds with its 95 % bootstrap
  interval (``tables/per_task_metrics.csv``), mean episode length, and the paper's value;
* seed 001's ordering SAC > TD3 > PPO > A2C, pair by pair, with P(X > Y) over seeds
  (``tables/per_task_improvement.csv``): a pair holds only when its interval lies above 0.5;
* for every TPE study with a final test (``bench tune --final-test``, scripts/seed001/tune.sh): its best
  configuration retrained on fresh seeds, Table 2 again (tests 1-10), the best-of-N tuning objective
  beside the retrained mean, P(tuned > preset) per algorithm and the ordering among the tuned ones.

Usage, from the repository root:
    python scripts/seed001/summarize.py [--runs results/seed001] [--grid reports/seed001/grid]
        [--report reports/seed001/report] [--tune reports/seed001/tune] [--tune-runs results/seed001-tune]
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

import pandas as pd

REPORT = Path(__file__).resolve().parents[2] / "reports" / "seed001"  # where summary.md goes
ENV = "BipedalWalker-v3"
PAPER = {"ppo": 181.3, "a2c": -122.2, "sac": 320.3, "td3": 278.6}  # seed 001 Table 2, Mean row
CLAIM = ("sac", "td3", "ppo", "a2c")  # seed 001's ordering by mean test reward


def _ci(e, lo, hi, fmt="{:.1f}") -> str:
    return f"{fmt.format(e)} [{fmt.format(lo)}, {fmt.format(hi)}]"


def pair_word(poi: pd.DataFrame, x: str, y: str) -> str:
    from bench.report.stats import pair_verdict

    v = pair_verdict(poi, x, y)
    if v is None:
        return f"{x} > {y}: no runs of one of them"
    word, p, lo, hi = v
    return f"{x} > {y}: {word} (P = {_ci(p, lo, hi, '{:.2f}')})"


def _scores(eps: pd.DataFrame, label: str) -> pd.DataFrame:
    """One score per run (mean return of its test episodes), labelled for a per_task comparison."""
    g = eps.groupby("seed")["return"].mean().reset_index(name="score")
    return g.assign(env=ENV, algo=label)


def tune_section(tune: Path, runs: Path, preset_eps: pd.DataFrame) -> list[str]:
    """Table 2 of the TPE studies' best configurations, retrained on fresh seeds; [] if none is tested."""
    import yaml

    from bench.report.stats import SMALL_N, pair_verdict, per_task

    studies = {a: tune / f"{a}-{ENV}" for a in CLAIM if (tune / f"{a}-{ENV}" / "test_rewards.csv").is_file()}
    if not studies:
        return []
    tests, rows, tuned_scores = {}, [], []
    for a, d in studies.items():
        best = yaml.safe_load((d / "best.yaml").read_text())
        eps = pd.read_csv(d / "test_rewards.csv")
        tests[a] = eps.groupby("episode")["return"].mean().to_numpy()
        steps = sorted({json.loads((runs / ENV / a / f"tune-{a}-{ENV}" / "final" / f"seed{s}" / "manifest.json")
                                   .read_text())["steps_done"] for s in sorted(eps.seed.unique())})
        tuned = _scores(eps, "tuned")
        metrics, poi = per_task(pd.concat([tuned, _scores(preset_eps[preset_eps.algo == a], "seed001")]))
        m = metrics.set_index("algo")
        v = pair_verdict(poi, "tuned", "seed001", env=ENV)
        t = m.loc["tuned"]
        b = m.loc["seed001"] if "seed001" in m.index else None
        rows.append(f"| {a} | {best['trial']} | {int(best['timesteps']):,} | {best['value']:.1f} | "
                    f"{', '.join(f'{x:,}' for x in steps)} | "
                    f"{' / '.join(f'{r.seed}: {r.score:.1f}' for r in tuned.itertuples())} | {_ci(t['mean'], t.lower, t.upper)} | "
                    f"{_ci(b['mean'], b.lower, b.upper) if b is not None else ''} | "
                    f"{(_ci(v[1], v[2], v[3], '{:.2f}') + ' ' + v[0]) if v else ''} | {PAPER.get(a, '')} |")
        tuned_scores.append(tuned.assign(algo=a))
    table = pd.DataFrame(tests, index=[f"Test-{i + 1}" for i in range(len(next(iter(tests.values()))))])
    table.loc["Mean"] = table.mean()
    table.loc["Seed 001 (paper), Mean"] = [PAPER.get(a, float("nan")) for a in table.columns]
    lines = ["", "## The TPE studies' best configurations, retrained on fresh seeds", "",
             f"From `{tune}` (`bench tune --final-test`: each study's best trial retrained at the preset grid's "
             "budget on seeds the study never saw, then the same 10 test episodes). The tuning objective is the "
             "best of N noisy trials at the reduced trial budget, so it is optimistically biased and measured at "
             "another budget: the retrained mean is the number to quote.", "",
             "### Table 2, tuned (each value the mean over the retrained seeds of test i)", "",
             table.round(1).to_markdown(), "",
             "### Tuned against preset `seed001` (independent seeds: tuned on the fresh seeds, preset on 0-2)", "",
             "| algo | best trial | trial budget | tuning objective (best of N) | retrained budget | retrained mean "
             "per seed | retrained mean [95% CI] | preset seed001 mean [95% CI] | P(tuned > preset) [95% CI] | paper |",
             "|---|---|---|---|---|---|---|---|---|---|", *rows]
    if len(studies) > 1:
        metrics, poi = per_task(pd.concat(tuned_scores))
        lines += ["", "### Seed 001's ordering among the tuned configurations", "",
                  f"* by mean: {' > '.join(metrics.sort_values('mean', ascending=False).algo)}"]
        lines += [f"* {pair_word(poi, x, y)}" for x, y in zip(CLAIM, CLAIM[1:])
                  if x in studies and y in studies]
    n = min(len(s) for s in tuned_scores)
    if n < SMALL_N:
        lines += ["", f"With {n} retrained seeds per study these intervals carry rliable's small-n warning "
                      f"(fewer than {SMALL_N} runs)."]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("results/seed001"))
    ap.add_argument("--grid", type=Path, default=Path("reports/seed001/grid"))
    ap.add_argument("--report", type=Path, default=Path("reports/seed001/report"))
    ap.add_argument("--tune", type=Path, default=Path("reports/seed001/tune"))
    ap.add_argument("--tune-runs", type=Path, default=Path("results/seed001-tune"))
    ap.add_argument("--out", type=Path, default=REPORT / "summary.md")
    args = ap.parse_args(argv)
    command = shlex.join(["python", "scripts/seed001/summarize.py", *(sys.argv[1:] if argv is None else argv)])

    table2 = pd.read_csv(args.grid / f"test_rewards_{ENV}.csv", index_col=0)
    metrics = pd.read_csv(args.report / "tables" / "per_task_metrics.csv")
    metrics = metrics[metrics.env == ENV]
    poi = pd.read_csv(args.report / "tables" / "per_task_improvement.csv")
    poi = poi[poi.env == ENV]
    eps = pd.read_csv(args.grid / "episodes.csv")
    eps = eps[eps.env == ENV]

    algos = [a for a in CLAIM if a in table2.columns] + [a for a in table2.columns if a not in CLAIM]
    shown = table2[algos].copy()
    shown.loc["Seed 001 (paper), Mean"] = [PAPER.get(a, float("nan")) for a in algos]
    lines = [f"# Seed 001's Table 2 from the committed campaign ({ENV})", "",
             f"Generated by `{command}` from `{args.grid}`, `{args.report}` and "
             f"`{args.runs}`.", "",
             "## Table 2: 10 test rewards per algorithm (deterministic policy, test seeds 1 000 000+i; each value "
             "the mean over seeds of test i)", "",
             shown.round(1).to_markdown(), "",
             "## Per algorithm", "",
             "| algo | budget (steps) | seeds | mean test return per seed | mean over seeds [95% CI] | mean length | "
             "paper |", "|---|---|---|---|---|---|---|"]
    for a in algos:
        sub = eps[eps.algo == a]
        per_seed = sub.groupby("seed")["return"].mean()
        m = metrics[metrics.algo == a]
        budget = sorted({json.loads((args.runs / ENV / a / f"seed{s}" / "manifest.json").read_text())["steps_done"]
                         for s in per_seed.index})
        ci = _ci(m["mean"].iloc[0], m["lower"].iloc[0], m["upper"].iloc[0]) if len(m) else ""
        lines.append(f"| {a} | {', '.join(f'{b:,}' for b in budget)} | {len(per_seed)} | "
                     f"{' / '.join(f'{v:.1f}' for v in per_seed)} | {ci} | {sub['length'].mean():.0f} | "
                     f"{PAPER.get(a, '')} |")
    lines += ["", "## Seed 001's ordering (SAC > TD3 > PPO > A2C)", "",
              "A pair holds when the 95 % interval of P(X > Y) over seeds lies above 0.5 (bootstrap over each "
              "algorithm's seeds, rliable).", ""]
    n_min = int(metrics["n_runs"].min()) if len(metrics) else 0
    if n_min < 5:
        few = ", ".join(f"{r.algo} {int(r.n_runs)}" for r in metrics.itertuples() if r.n_runs < 5)
        lines += [f"**Seeds per algorithm below rliable's 5 ({few}): these intervals are not reliable**, and a "
                  "pair with one seed on a side only says how that seed compares; read the per-seed means above.",
                  ""]
    order = " > ".join(metrics.sort_values("mean", ascending=False).algo)
    lines.append(f"* by mean: {order}")
    for x, y in zip(CLAIM, CLAIM[1:]):
        lines.append(f"* {pair_word(poi, x, y)}")
    lines += tune_section(args.tune, args.tune_runs, eps)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
