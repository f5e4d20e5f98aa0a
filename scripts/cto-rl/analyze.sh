#!/bin/sh
# After (part of) the campaign: success by height, report, speed to success, success vs env steps.
# RUNS may point at the whole campaign or at one env's folder; EPISODES per height and run
# (60 per height and run -> 180 per height and method over 3 seeds: Wilson 95 % half-width <= 7.3 %).
RUNS=${RUNS:-results/cto-rl/campaign}
OUT=${OUT:-reports/cto-rl}
EPISODES=${EPISODES:-60}
WORKERS=${WORKERS:-2}
python -m bench evaluate --runs "$RUNS" --sweep height=0:0.4:0.05 --episodes "$EPISODES" --workers "$WORKERS" \
  --report-dir "$OUT/evaluate" --quiet
python -m bench report --runs "$RUNS" --episodes-table "$OUT/evaluate/episodes.csv" --report-dir "$OUT/report"
python -m bench.ctorl.speed --runs "$RUNS" --heights 0:0.4:0.05 --episodes 20 --out "$OUT/speed"
python -m bench.ctorl.curves --runs "$RUNS" --out "$OUT/curves"
