# The README's main job: every algorithm on Hopper-v5 at a small budget (minutes per run).
# A smoke budget: it measures warm-up (SAC/TD3 act randomly for their 10 000 learning_starts
# steps, VPG makes 5 updates), not the algorithms; the paper-tpe and paper-pg grids are
# the benchmarks.
description: every algorithm on Hopper-v5, 2 seeds x 20 000 steps (a smoke budget)
envs: [Hopper-v5]
algos: [vpg, trpo, ppo, a2c, sac, td3]
seeds: 0-1
timesteps: 20000
preset: tuned
test_episodes: 10
smoke_budget: true
