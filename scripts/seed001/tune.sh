#!/bin/sh
# Paper 001's TPE studies (issue 13): one study per algorithm on BipedalWalker-v3 over exactly the
# hyperparameters paper 001 tuned (packaged spaces studies/paper-tpe_<algo>.yaml: learning rate,
# discount, GAE lambda, entropy coefficient, Polyak tau), on top of preset paper-tpe (its Table 1 for
# everything the space does not sample), 2 tuning seeds per trial (0, 1), 20 trials, median pruning,
# 2 workers. Each study's best configuration is then retrained on the 3 fresh seeds 2-4 at the full
# budget of the preset grid (on-policy 1M, off-policy 300k) and tested on the same 10 test episodes
# as every other Table 2 (test seeds 1 000 000 + i).
#
# Per-trial budgets are reduced to fit this 2-core machine (reports/campaign/budget.md):
# on-policy 100k steps, evaluated every 20k (the objective is the mean of the last 3 evaluations:
# 60k, 80k, 100k); off-policy 30k, evaluated every 6k (18k, 24k, 30k).
#
# Resumable: rerun the script. A study continues to its 20 trials, a complete one is skipped, and
# the final test reuses complete final runs and resumes interrupted ones (bench tune --final-test).
# Run it from a clean worktree of one commit so that every manifest names that commit.
# ALGOS="ppo a2c" limits it to some studies.
# It passes the old names of space and preset (seed001_<algo>, seed001: the same files, as
# bench list shows): the studies record the preset's name, and their summaries and best.yaml print it,
# so a rerun writes reports/seed001/tune as committed.
set -eu
OUT=${OUT:-results/seed001-tune}
REPORT=${REPORT:-reports/seed001/tune}
STORE=${STORE:-$OUT/studies.journal}
ALGOS=${ALGOS:-ppo a2c sac td3}
for algo in $ALGOS; do
  case $algo in
    ppo|a2c) budget="--timesteps 100000 --eval-freq 20000 --final-timesteps 1000000" ;;
    sac|td3) budget="--timesteps 30000 --eval-freq 6000 --final-timesteps 300000" ;;
    *) echo "error: unknown algorithm '$algo' (paper 001 tunes ppo, a2c, sac, td3)" >&2; exit 2 ;;
  esac
  # shellcheck disable=SC2086 # $budget is a list of flags
  python -m bench tune --algo "$algo" --env BipedalWalker-v3 --space "seed001_$algo" --preset seed001 \
    --seeds-per-trial 2 --trials 20 --workers 2 $budget --final-test --final-seeds 3 \
    --storage "$STORE" --out "$OUT" --report-dir "$REPORT"
done
# paper 001's Tables 1 (optimal hyperparameters) and 2 (test rewards of the retrained best) from the storage
python -m bench tune --tables --env BipedalWalker-v3 --storage "$STORE" --out "$REPORT/tables"
