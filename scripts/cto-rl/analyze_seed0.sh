#!/bin/sh
# Evaluation of the seed-0 campaign cells (both tasks, 1M steps) and the seed-0 jump-up ablation
# (session of 2026-12-13). Run from a clean checkout of the evaluating commit (recorded in
# reports/cto-rl/README.md), 2 processes at most at any time:
#   cd <checkout> && RES=$MAIN/results/cto-rl REP=$MAIN/reports/cto-rl \
#     nohup nice -n 10 sh $MAIN/scripts/cto-rl/analyze_seed0.sh > $MAIN/results/cto-rl/analyze.log 2>&1 &
# 40 episodes per height and run: Wilson 95 % half-width <= 14.8 % per height and method (n = 1 seed).
RES=${RES:-results/cto-rl}
REP=${REP:-reports/cto-rl}
EPISODES=${EPISODES:-40}
SCRIPTS=$(dirname "$0")
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
set -x
python -m bench evaluate --runs "$RES/campaign" --sweep height=0:0.4:0.05 --episodes "$EPISODES" --workers 2 \
  --report-dir "$REP/seed0/evaluate" --quiet
python -m bench evaluate --runs "$RES/ablation" --sweep height=0:0.4:0.05 --episodes "$EPISODES" --workers 2 \
  --report-dir "$REP/ablation/evaluate" --quiet
# two single-process jobs side by side
python -m bench.ctorl.speed --runs "$RES/campaign" --heights 0:0.4:0.05 --episodes 20 --out "$REP/seed0/speed" &
python "$SCRIPTS/track.py" --runs "$RES" --heights 0,0.1,0.2,0.3 --episodes 10 --out "$REP/ablation/track" &
wait
python -m bench report --runs "$RES/campaign" --episodes-table "$REP/seed0/evaluate/episodes.csv" --report-dir "$REP/seed0/report"
python -m bench.ctorl.curves --runs "$RES/campaign" --out "$REP/seed0/curves"
for v in "$RES"/ablation/*/; do  # one per variant (curves groups by algorithm; every variant is cto-rl)
  python -m bench.ctorl.curves --runs "$v" --out "$REP/ablation/curves/$(basename "$v")"
done
python "$SCRIPTS/variants.py" --episodes "$REP/seed0/evaluate/episodes.csv" "$REP/ablation/evaluate/episodes.csv" \
  --out "$REP/ablation/variants"
