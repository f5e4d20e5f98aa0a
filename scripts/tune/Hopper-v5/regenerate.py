"""Rebuild Hopper-v5's Tables 1 and 2 and the study summary from committed files (no retraining).

The 24-trial study ppo-Hopper-v5 ran on a journal file that was not committed; its
report folder (reports/tune/ppo-Hopper-v5/: trials.csv, best.yaml, importances.csv) was. The
final test (Table 2) is the best configuration retrained on the 3 fresh seeds that
`bench tune --final-test` picks (2, 3, 4: after the tuning seeds 0, 1) with
`bench train`, and tested with `bench evaluate` (10 episodes per seed); its committed
episodes table is results/final-test/ppo-Hopper-v5/tables/episodes.csv (commands in
reports/tune/ppo-Hopper-v5/README.md). This script copies those episodes into
reports/tune/ppo-Hopper-v5/test_rewards.csv in the layout `bench tune --final-test` writes, loads
everything into an in-memory Optuna study (same parameters, values, states and final
test summary, bench.tune.final.summary) and writes the tables with the function
`bench tune --tables` uses (bench.tune.report.write_env_tables) and summary.md with
the study report's summary writer, so the committed files have the current format
and name their source.

    python scripts/tune/Hopper-v5/regenerate.py
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import warnings

import optuna
import pandas as pd
import yaml
from optuna.distributions import CategoricalDistribution, FloatDistribution
from optuna.trial import TrialState, create_trial

from bench.io import atomic_write_csv
from bench.tune.final import FINAL_ATTR, summary
from bench.tune.report import _write_summary, write_env_tables
from bench.tune.space import decode_params, load_space

REPO = Path(__file__).resolve().parents[3]  # this script is scripts/tune/Hopper-v5/regenerate.py
REPORT = REPO / "reports" / "tune" / "Hopper-v5"  # the per-env tables it writes
STUDY = REPORT.parent / "ppo-Hopper-v5"
FINAL = REPO / "results" / "final-test" / "ppo-Hopper-v5"  # bench train --seeds 2-4 + bench evaluate


def distributions(space) -> dict:
    out = {}
    for name, p in space.params.items():
        out[name] = (CategoricalDistribution(p.choices) if p.type == "categorical"
                     else FloatDistribution(p.low, p.high, log=p.log))
    return out


def final_tests(best: dict) -> pd.DataFrame:
    """The final test's episodes (bench evaluate's episodes.csv) as `bench tune --final-test`
    writes them (algo, env, seed, episode, return, length, run_dir), into test_rewards.csv."""
    eps = pd.read_csv(FINAL / "tables" / "episodes.csv")
    eps = eps[(eps["env"] == best["env"]) & (eps["algo"] == best["algo"])]
    seeds = sorted(int(s) for s in eps["seed"].unique())
    tuning = set(best["seeds"])
    if tuning & set(seeds):
        raise SystemExit(f"final-test seeds {seeds} overlap the tuning seeds {sorted(tuning)}")
    tests = eps[["algo", "env", "seed", "episode", "return", "length", "run_dir"]].sort_values(
        ["seed", "episode"]).reset_index(drop=True)
    atomic_write_csv(STUDY / "test_rewards.csv", tests)
    return tests


def rebuild():
    best = yaml.safe_load((STUDY / "best.yaml").read_text())
    trials = pd.read_csv(STUDY / "trials.csv")
    tests = final_tests(best)
    space = load_space("ppo")
    with warnings.catch_warnings():  # list choices (net_arch) are fine in memory
        warnings.simplefilter("ignore", UserWarning)
        dists = distributions(space)
    study = optuna.create_study(study_name=best["study"], direction="maximize")
    t0 = dt.datetime(2026, 1, 1)
    for row in trials.itertuples():
        params = {k[len("params_"):]: getattr(row, k) for k in trials.columns if k.startswith("params_")}
        params = {k: (int(v) if isinstance(dists[k], CategoricalDistribution) else float(v))
                  for k, v in params.items()}
        if row.number == best["trial"]:  # best.yaml keeps full precision (trials.csv rounds the last digits)
            params = {k: best["hyperparams"][k] for k in params}
        state = TrialState[row.state]
        study.add_trial(create_trial(
            state=state, value=row.value if state == TrialState.COMPLETE else None, params=params,
            distributions={k: dists[k] for k in params},
            intermediate_values={int(row.last_step): float(row.last_intermediate)},
            user_attrs={"hyperparams": decode_params(space, params, {"n_envs": 1}), "run_dir": row.run_dir},
        ))
    for key in ("algo", "env", "timesteps", "seeds", "preset", "objective", "suite_version"):
        study.set_user_attr(key, best[key])
    episodes = tests.groupby("seed").size()
    if episodes.nunique() != 1:
        raise SystemExit(f"unequal test episodes per seed: {episodes.to_dict()}")
    study.set_user_attr(FINAL_ATTR, summary(tests, best["timesteps"], int(episodes.iloc[0])))
    return study, trials


def write_summary(study, trials) -> Path:
    """summary.md with the study report's writer (trials.csv's wall times, importances.csv's values)."""
    imp = pd.read_csv(STUDY / "importances.csv")
    return _write_summary(study, trials, dict(zip(imp["param"], imp["importance"])), STUDY / "summary.md",
                          str(imp["evaluator"].iloc[0]))


if __name__ == "__main__":
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study, trials = rebuild()
    written = write_env_tables([study], "Hopper-v5", REPORT,
                               f"{STUDY.relative_to(REPO)} (trials.csv, best.yaml; the journal was not committed; "
                               f"final test: test_rewards.csv from {FINAL.relative_to(REPO)}, bench train + "
                               f"bench evaluate)")
    written += [STUDY / "test_rewards.csv", write_summary(study, trials)]
    print("\n".join(str(p) for p in written))
