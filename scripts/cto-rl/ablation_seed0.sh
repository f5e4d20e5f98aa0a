#!/bin/sh
# CTO-RL ablation, seed 0 only, jump-up only (issue 9, session of 2026-12-13): one cell per
# variant, two chains of 1-worker `bench grid` calls side by side (= the 2 cores; a 1-cell grid
# call uses one worker, so a sequential script would leave a core idle). Each variant has its own
# grid folder (every variant is the algorithm cto-rl); the ppo baseline at the same budget and
# seed comes from the same grid command with `--algos ppo`. Chains in priority order: the
# comparable pair (ppo, w_imi 0.5) first, then the remedies of the diagnosis (rsi, wide kernels),
# then residual and the w_imi points.
# Resumable: rerun the same command (finished cells are skipped, interrupted ones resume).
# Run from the clean campaign worktree (its code, its commit in every manifest):
#   cd $MAIN/../campaign && T=500000 ROOT=$MAIN/results/cto-rl/ablation \
#     REPORT=$MAIN/reports/cto-rl/ablation \
#     nohup nice -n 10 sh $MAIN/scripts/cto-rl/ablation_seed0.sh > $MAIN/results/cto-rl/ablation.log 2>&1 &
T=${T:-500000}
SEEDS=${SEEDS:-0}
ENVS=${ENVS:-LaikagoJumpUp-v0}
ROOT=${ROOT:-results/cto-rl/ablation}
REPORT=${REPORT:-reports/cto-rl/ablation}
EVAL_FREQ=${EVAL_FREQ:-50000}
# wide kernels: motion_imitation's scales (5 / 0.1 / 40 / 20 / 2) divided by 10
WIDE="--set k_pose=0.5 --set k_vel=0.01 --set k_ee=4.0 --set k_root_pose=2.0 --set k_root_vel=0.2"
run() {  # name, algo, then --set arguments
  name=$1; algo=$2; shift 2
  echo "=== $(date -u +%FT%TZ) start $name"
  python -m bench grid --grid seed000 --envs "$ENVS" --algos "$algo" --seeds "$SEEDS" --timesteps "$T" \
    --eval-freq "$EVAL_FREQ" --workers 1 --out "$ROOT/$name" --report-dir "$REPORT/$name" "$@"
  echo "=== $(date -u +%FT%TZ) end $name rc=$?"
}
(
  run ppo ppo
  run rsi cto-rl --set rsi=true
  run residual cto-rl --set residual=true
  run w0.75 cto-rl --set w_imi=0.75
) > "$ROOT.chainA.log" 2>&1 &
(
  run w0.50 cto-rl --set w_imi=0.5
  run wide cto-rl $WIDE
  run w0.25 cto-rl --set w_imi=0.25
  run w0.00 cto-rl --set w_imi=0.0
) > "$ROOT.chainB.log" 2>&1 &
wait
echo "=== $(date -u +%FT%TZ) ablation done"
