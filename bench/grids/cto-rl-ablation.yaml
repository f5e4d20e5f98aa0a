# The CTO-RL ablation (issue 9): jump-up, seed 0, one grid folder per variant (every variant but ppo is
# the algorithm cto-rl, and `bench grid` compares algorithms). Reproduces the committed
# results/cto-rl/ablation/<variant>/ (each grid.json records grid seed000 with these cells) and the
# tables reports/cto-rl/ablation/<variant>/.
# A rerun trains the same runs into a fresh --out (every hyperparameter the committed manifests record
# is what this file resolves: tests/grid/test_campaigns.py); the committed cto-rl folders predate the
# imitation keys added since, so `bench grid` refuses to continue them in place (other hyperparameters).
# The whole study (every variant, the swept test episodes, the analysis below and the 1 M extensions) is the campaign
# bench/campaigns/cto-rl-ablation.yaml: `bench campaign run cto-rl-ablation` (into runs/campaign/);
# `bench campaign show cto-rl-ablation --root .` prints the committed run's commands, one variant e.g.
#   bench grid --grid cto-rl-ablation --variant rsi --workers 1 --out results/cto-rl/ablation/rsi --report-dir reports/cto-rl/ablation/rsi
# The ablation ran two such one-worker calls side by side (the 2 cores), in priority order: ppo and
# w0.50 (the comparable pair), rsi and wide (the diagnosis's remedies), residual, w0.75, w0.25, w0.00.
# ppo and w0.50 are the campaign's seed-0 jump-up runs up to 500k (bench/grids/cto-rl-campaign.yaml).
# The larger version, seeds 0-1 at 2 workers per call, is --seeds 0-1 --workers 2 (not run).
# Extended to 1 M steps (results/cto-rl/ablation/<variant>.1M/, the six non-default variants): the 500k
# folder copied with its checkpoints (cp -a runs/cto-rl/ablation/rsi runs/cto-rl/ablation/rsi.1M), then
# the same command with --timesteps 1000000, --out runs/cto-rl/ablation/rsi.1M (committed:
# results/cto-rl/ablation/rsi.1M) continues the copy from its final checkpoint. space.1M was trained
# at 1 M from step 0 (its variant says so).
# Analysis (40 episodes per height and run): the campaign's evaluate step, then
#   python scripts/cto-rl/track.py --runs results/cto-rl --heights 0,0.1,0.2,0.3 --episodes 10 --out reports/cto-rl/ablation/track
#   python -m bench.ctorl.curves --runs results/cto-rl/ablation/<variant> --out reports/cto-rl/ablation/curves/<variant>   (each variant)
#   python scripts/cto-rl/variants.py --episodes reports/cto-rl/seed0/evaluate/episodes.csv reports/cto-rl/ablation/evaluate/episodes.csv --out reports/cto-rl/ablation/variants
# and at 1 M, for each extended variant: bench evaluate --runs results/cto-rl/ablation/<variant>.1M (same
# flags, --workers 1, --report-dir reports/cto-rl/ablation/evaluate_1M/<variant>); track.py --runs
# results/cto-rl/ablation/<variant>.1M --out reports/cto-rl/ablation/track_1M/<variant>; bench.ctorl.curves
# --out reports/cto-rl/ablation/curves/<variant>.1M; then variants.py --episodes
# reports/cto-rl/seed0/evaluate/episodes.csv reports/cto-rl/ablation/evaluate_1M/*/episodes.csv --out
# reports/cto-rl/ablation/variants_1M.
description: CTO-RL ablation on LaikagoJumpUp-v0, seed 0, 500k steps per variant (issue 9)
envs: [LaikagoJumpUp-v0]
algos: [cto-rl]
seeds: [0]
timesteps: 500000
preset: tuned
algo_overrides:  # the committed runs predate imitation v2, the default since issue 28 (a manifest without the key is v1)
  cto-rl: {imitation: v1}
eval: {freq: 50000}
test_episodes: 10
variants:
  ppo: {algos: [ppo], algo_overrides: {}}  # the baseline at the same budget and seed
  w0.50: {overrides: {w_imi: 0.5}}         # the default: w_imi 0.5, no rsi, no residual, motion_imitation's kernels
  w0.00: {overrides: {w_imi: 0.0}}         # the wrapper's 14 extra inputs, no imitation reward
  w0.25: {overrides: {w_imi: 0.25}}
  w0.75: {overrides: {w_imi: 0.75}}
  rsi: {overrides: {rsi: true}}
  residual: {overrides: {residual: true}}
  wide:                                    # motion_imitation's kernel scales (5 / 0.1 / 40 / 20 / 2) divided by 10
    overrides: {k_pose: 0.5, k_vel: 0.01, k_ee: 4.0, k_root_pose: 2.0, k_root_vel: 0.2}
  space.1M:                                # the space clock (reports/cto-rl/README.md), 1 M steps from step 0
    overrides: {clock: space}
    timesteps: 1000000
    eval: {freq: 100000}
