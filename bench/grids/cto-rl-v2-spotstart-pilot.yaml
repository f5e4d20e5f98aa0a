# Issue 28's spot-start pilot: the stop-then-jump pilot (bench/grids/cto-rl-v2-stopjump-pilot.yaml:
# 106/360 evaluation successes against ppo + aids' 151/360 at 2 M steps) with one change, the block
# distance curriculum x_curriculum [0.0, 0.02] instead of [1.0, 0.5]: training blocks start where the
# reference starts (block x = 0, the robot on the reference's start spot at rest, hand-over at reset)
# and move away by 2 cm per success of that env instance, so the jumps are learned before the
# approach (the stop pilot never learned to stop, and started on the spot jumped 1/20 at 0.2 m).
# Everything else as the stop pilot: imitation v2 + residual + approach stop, the robust CTO v2
# jump-up buffer (pass3), the other aids, LaikagoJumpUp-v1, seed 0, 2 M steps, paper 000's task at
# evaluation (block x ~ U[0, 10], height ~ U[0, 0.4]). The x curriculum is an env-side aid: a ppo
# baseline with the same aids is the comparison a campaign would need.
# Then: bench evaluate --runs <out> --sweep height=0:0.4:0.05 --episodes 40
description: pilot, cto-rl (imitation v2 + residual + approach stop, CTO v2 buffer) with the block starting on the reference's start spot, LaikagoJumpUp-v1, seed 0 (issue 28)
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
    x_curriculum: [0.0, 0.02]
    height_levels: 8
    height_start_level: 1
eval: {freq: 100000, episodes: 20}
test_episodes: 10
