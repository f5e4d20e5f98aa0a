#!/bin/sh
# Extend two finished 500k ablation cells to 1 M steps (the campaign's budget) and evaluate them.
# The 500k folder is kept: it is copied to <variant>.1M (checkpoints included) and `bench grid`
# with --timesteps 1000000 continues the copy from its final checkpoint (manifest sessions).
# Training from the clean campaign worktree (its commit), evaluation from a clean checkout of the
# evaluating commit (EVAL), 2 processes at a time:
#   V1=rsi S1="--set rsi=true" V2=wide S2="--set k_pose=0.5 ..." EVAL=$MAIN/../h8-eval \
#     nohup nice -n 10 sh $MAIN/scripts/cto-rl/extend_1M.sh > $MAIN/results/cto-rl/extend.<V1>-<V2>.log 2>&1 &
# (rsi and wide were extended with the same commands written out by hand: results/cto-rl/extend.log,
# analyze_1M.log.)
MAIN=${MAIN:-$(cd "$(dirname "$0")/../.." && pwd)}  # the main checkout (this script is in its scripts/cto-rl/)
R=${R:-$MAIN/results/cto-rl/ablation}
O=${O:-$MAIN/reports/cto-rl/ablation}
CAMPAIGN=${CAMPAIGN:-$MAIN/../campaign}
EVAL=${EVAL:-$MAIN/../h8-eval}
HERE=$(cd "$(dirname "$0")" && pwd)
set -x
for v in "$V1" "$V2"; do [ -d "$R/$v.1M" ] || cp -a "$R/$v" "$R/$v.1M"; done
cd "$CAMPAIGN" || exit 1
# shellcheck disable=SC2086
python -m bench grid --grid seed000 --envs LaikagoJumpUp-v0 --algos cto-rl --seeds 0 --timesteps 1000000 \
  --eval-freq 50000 --workers 1 --out "$R/$V1.1M" --report-dir "$O/$V1.1M" $S1 > "$R/../ablation.$V1.1M.log" 2>&1 &
# shellcheck disable=SC2086
python -m bench grid --grid seed000 --envs LaikagoJumpUp-v0 --algos cto-rl --seeds 0 --timesteps 1000000 \
  --eval-freq 50000 --workers 1 --out "$R/$V2.1M" --report-dir "$O/$V2.1M" $S2 > "$R/../ablation.$V2.1M.log" 2>&1 &
wait
cd "$EVAL" || exit 1
export PYTHONPATH="$EVAL"
for v in "$V1" "$V2"; do
  python -m bench evaluate --runs "$R/$v.1M" --sweep height=0:0.4:0.05 --episodes 40 --workers 1 \
    --report-dir "$O/evaluate_1M/$v" --quiet &
done
wait
for v in "$V1" "$V2"; do
  python "$HERE/track.py" --runs "$R/$v.1M" --heights 0,0.1,0.2,0.3 --episodes 10 --out "$O/track_1M/$v" &
done
wait
for v in "$V1" "$V2"; do python -m bench.ctorl.curves --runs "$R/$v.1M" --out "$O/curves/$v.1M"; done
python "$HERE/variants.py" --episodes $MAIN/reports/cto-rl/seed0/evaluate/episodes.csv "$O"/evaluate_1M/*/episodes.csv \
  --out "$O/variants_1M"
