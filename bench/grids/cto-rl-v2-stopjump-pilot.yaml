# Issue 28's stop-then-jump pilot: the recipe pilot (bench/grids/cto-rl-v2-recipe-pilot.yaml: 13/360
# evaluation successes against ppo + aids' 151/360) with one change, `approach: stop` (bench/ctorl/approach.py):
# the policy is paid to arrive the way the CTO v2 references start (standing at the reference's start
# spot), the hand-over fires only there at rest, and training episodes that run past the spot end.
# Everything else as the recipe pilot: imitation v2 + residual, the robust CTO v2 jump-up buffer (pass3),
# the ppo pilot's training aids, LaikagoJumpUp-v1, seed 0, 2 M steps, paper 000's task at evaluation.
# Then: bench evaluate --runs <out> --sweep height=0:0.4:0.05 --episodes 40
description: pilot, cto-rl (imitation v2 + residual + approach stop, CTO v2 buffer) with training aids on LaikagoJumpUp-v1, seed 0 (issue 28)
envs: [LaikagoJumpUp-v1]
algos: [cto-rl]
seeds: [0]
timesteps: 2000000
preset: tuned
overrides:
  imitation: v2
  residual: true
  approach: stop
  buffer: results/cto-v2/jump_up/pass3/curricular
  train_env_kwargs:
    success_end_steps: 10
    success_bonus: 20.0
    x_curriculum: [1.0, 0.5]
    height_levels: 8
    height_start_level: 1
eval: {freq: 100000, episodes: 20}
test_episodes: 10
