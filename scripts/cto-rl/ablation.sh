#!/bin/sh
# CTO-RL ablation (issue 9) at a smaller budget, after the campaign (both use the 2 cores):
# w_imi in {0, 0.25, 0.5, 0.75} (0.5 = the default, rsi and residual off), then rsi on and residual
# on at the default w_imi. w_imi = 0 keeps the wrapper's 14 extra inputs but no imitation reward:
# it separates the observation from the reward. One grid folder per variant (bench grid compares
# algorithms, and every variant is the algorithm cto-rl); the ppo baseline of each seed comes
# from the campaign at the same seeds (its curve up to T).
# Resumable: rerun the same command.
T=${T:-500000}
SEEDS=${SEEDS:-0-1}
ENVS=${ENVS:-LaikagoJumpUp-v0}
ROOT=${ROOT:-results/cto-rl/ablation}
REPORT=${REPORT:-reports/cto-rl/ablation}
run() {  # name, then --set arguments
  name=$1; shift
  python -m bench grid --grid seed000 --envs "$ENVS" --algos cto-rl --seeds "$SEEDS" --timesteps "$T" \
    --eval-freq 50000 --workers 2 --out "$ROOT/$name" --report-dir "$REPORT/$name" "$@"
}
run w0.00 --set w_imi=0.0
run w0.25 --set w_imi=0.25
run w0.50 --set w_imi=0.5
run w0.75 --set w_imi=0.75
run rsi --set rsi=true
run residual --set residual=true
