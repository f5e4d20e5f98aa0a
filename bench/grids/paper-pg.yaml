# Paper 002 (VPG/TRPO/PPO on MuJoCo; formerly grid seed002): VPG, TRPO, PPO on three MuJoCo tasks with
# the paper's Tables 1-3 translated to SB3 (preset paper-pg, formerly seed002). Budget from issue 13: 5 seeds, >= 300k environment steps per run.
# The study (this grid, its report, and the same at preset tuned) is the campaign bench/campaigns/paper-pg.yaml:
# `bench campaign run paper-pg`; `bench campaign show paper-pg --root .` prints the committed run's commands.
description: paper 002, VPG/TRPO/PPO on MuJoCo (HalfCheetah-v5, Hopper-v5, Walker2d-v5)
envs: [HalfCheetah-v5, Hopper-v5, Walker2d-v5]
algos: [vpg, trpo, ppo]
seeds: 0-4
timesteps: 300000
preset: paper-pg
test_episodes: 10
