#!/bin/sh
# Evaluation of all 12 campaign cells (LaikagoJumpUp/Hurdle x cto-rl/ppo x seeds 0-2, 1 M steps each).
# Run from a clean checkout of the evaluating commit (recorded in reports/cto-rl/README.md), 2 processes
# at most at any time:
#   cd <checkout> && RES=$MAIN/results/cto-rl REP=$MAIN/reports/cto-rl \
#     nohup nice -n 10 sh $MAIN/scripts/cto-rl/analyze_seeds012.sh > $MAIN/results/cto-rl/analyze012.log 2>&1 &
# 40 episodes per height, run and seed; episode seeds 1 000 000+i are the same for every run, so the seed-0
# rows repeat reports/cto-rl/seed0/evaluate exactly (a check that the evaluation is deterministic).
RES=${RES:-results/cto-rl}
REP=${REP:-reports/cto-rl}
EPISODES=${EPISODES:-40}
OUT="$REP/seeds012"
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
set -ex
python -m bench evaluate --runs "$RES/campaign" --sweep height=0:0.4:0.05 --episodes "$EPISODES" --workers 2 \
  --report-dir "$OUT/evaluate" --quiet
python -m bench report --runs "$RES/campaign" --episodes-table "$OUT/evaluate/episodes.csv" --report-dir "$OUT/report"
python -m bench.ctorl.curves --runs "$RES/campaign" --out "$OUT/curves"
