# Issue 28's combined pilot, before the campaign: cto-rl with the three changes together on seed
# 000's task (height ~ U[0, 0.4], block x ~ U[0, 10] at evaluation), LaikagoJumpUp-v1, seed 0:
# the v2 imitation wrapper (bench/ctorl/imitation_v2.py) with residual actions (the setting that
# passed the one-stage pilot, reports/cto-rl-v2/pilot-imitation), the robust CTO v2 jump-up buffer
# (results/cto-v2/jump_up/pass3: 8/9 stages >= 80 % from perturbed starts) and the same training
# aids as the ppo pilot (bench/grids/cto-rl-v2-pilot.yaml), so its result compares with that pilot's
# (reports/cto-rl-v2/pilot-ppo-aids: 6/40 at 0.25 m, 0/40 above, at 2 M steps).
# Then: bench evaluate --runs <out> --sweep height=0:0.4:0.05 --episodes 40
description: pilot, cto-rl (imitation v2 + residual, CTO v2 buffer) with training aids on LaikagoJumpUp-v1, seed 0 (issue 28)
envs: [LaikagoJumpUp-v1]
algos: [cto-rl]
seeds: [0]
timesteps: 2000000
preset: tuned
overrides:
  imitation: v2
  residual: true
  buffer: results/cto-v2/jump_up/pass3/curricular
  train_env_kwargs:
    success_end_steps: 10
    success_bonus: 20.0
    x_curriculum: [1.0, 0.5]
    height_levels: 8
    height_start_level: 1
eval: {freq: 100000, episodes: 20}
test_episodes: 10
