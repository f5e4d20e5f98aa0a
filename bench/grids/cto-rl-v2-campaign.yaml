# Issue 28, step 4: the campaign. Both v1 tasks x {ppo, cto-rl} x 3 seeds x 10 M env steps, both
# methods with the same training aids (envs/laikago/aids.py, training envs only; evaluation is
# paper 000's task: height ~ U[0, 0.4], block x ~ U[0, 10]) and the same tuned PPO preset, so the
# baseline is plain ppo on the same env, aids, hyperparameters and budget. cto-rl: the v2 imitation
# wrapper with residual actions and the env's default v1 buffer (bench/ctorl/buffers).
# The ppo cells do not depend on the cto-rl recipe and may run first (`--algos ppo`); the grid
# checks each cell's hyperparameters on every rerun, so one --out folder holds both methods.
# Rerun the same command to resume after any interruption. Then:
#   bench evaluate --runs <out> --sweep height=0:0.4:0.05 --episodes 40 ; bench report
description: campaign, cto-rl vs ppo with training aids on LaikagoJumpUp-v1 and LaikagoHurdle-v1, 3 seeds x 10 M steps (issue 28)
envs: [LaikagoJumpUp-v1, LaikagoHurdle-v1]
algos: [ppo, cto-rl]
seeds: 0-2
timesteps: 10000000
preset: tuned
algo_overrides:
  cto-rl: {imitation: v2, residual: true}
overrides:
  train_env_kwargs:
    success_end_steps: 10
    success_bonus: 20.0
    x_curriculum: [1.0, 0.5]
    height_levels: 8
    height_start_level: 1
eval: {freq: 250000, episodes: 20}
test_episodes: 10
