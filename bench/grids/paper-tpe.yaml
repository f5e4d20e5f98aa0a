# Paper 001 (TPE on BipedalWalker; formerly grid seed001): PPO, A2C, SAC, TD3 on BipedalWalker-v3 with
# the paper's Table 1 (preset paper-tpe, formerly seed001).
# Budgets from issue 13: on-policy >= 1M steps, off-policy >= 300k steps, >= 3 seeds.
# The study (this grid, its report, and the same at preset tuned) is the campaign bench/campaigns/paper-tpe.yaml:
# `bench campaign run paper-tpe`; `bench campaign show paper-tpe --root .` prints the committed run's commands.
description: paper 001, TPE on BipedalWalker (PPO, A2C, SAC, TD3 on BipedalWalker-v3, Table 1 hyperparameters)
envs: [BipedalWalker-v3]
algos: [ppo, a2c, sac, td3]
seeds: 0-2
timesteps: 1000000
budgets:
  BipedalWalker-v3/sac: 300000
  BipedalWalker-v3/td3: 300000
preset: paper-tpe
test_episodes: 10
