# Issue 28's pilot gate ("Test first" of step 1): plain PPO with the training aids on the faster
# LaikagoJumpUp-v1 at 2 M steps, seed 0, must reach non-zero success at >= 0.25 m (the v0 1 M
# campaign without aids: 3 successes in 480 episodes at 0.25 m). The aids go to the training envs
# only (train_env_kwargs); periodic and test evaluations run paper 000's task (height ~ U[0, 0.4],
# x ~ U[0, 10]). Aids (envs/laikago/aids.py): truncate 10 steps after the first success, +20 once
# at success, block distance from 1 m growing 0.5 m per success, 8 adaptive height levels.
# Then: bench evaluate --runs <out> --sweep height=0:0.4:0.05 --episodes 40
description: pilot, ppo with training aids on LaikagoJumpUp-v1, seed 0, 2 M steps (issue 28)
envs: [LaikagoJumpUp-v1]
algos: [ppo]
seeds: [0]
timesteps: 2000000
preset: tuned
overrides:
  train_env_kwargs:
    success_end_steps: 10
    success_bonus: 20.0
    x_curriculum: [1.0, 0.5]
    height_levels: 8
    height_start_level: 1
eval: {freq: 100000, episodes: 20}
test_episodes: 10
