#!/bin/sh
# The CTO-RL campaign (issue 9): both Laikago tasks x {cto-rl, ppo} x seeds 0-2 through `bench grid`.
# Seed by seed, so that each seed's comparable pairs (cto-rl and ppo on jump-up, then on hurdle)
# train side by side first (`bench grid` orders cells env > algo > seed). The last call names all
# seeds: it trains seed 2 and writes the tables over every cell. Resumable: rerun this script
# (finished cells are skipped, interrupted ones resume from their checkpoints).
# Run from a clean checkout (worktree) of the commit recorded in reports/cto-rl/README.md:
#   T=2000000 OUT=$MAIN/results/cto-rl/campaign REPORT=$MAIN/reports/cto-rl/campaign \
#     nohup nice -n 10 sh scripts/cto-rl/campaign.sh > $MAIN/results/cto-rl/campaign.log 2>&1 &

T=${T:-2000000}
OUT=${OUT:-results/cto-rl/campaign}
REPORT=${REPORT:-reports/cto-rl/campaign}
EVAL_FREQ=${EVAL_FREQ:-100000}
for SEEDS in 0 1 0-2; do
  python -m bench grid --grid seed000 --seeds "$SEEDS" --timesteps "$T" --eval-freq "$EVAL_FREQ" \
    --workers 2 --out "$OUT" --report-dir "$REPORT"
done
