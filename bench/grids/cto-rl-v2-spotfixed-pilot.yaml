# Issue 28's fixed-spot pilot: can cto-rl learn the jumps of all nine stages when every training
# episode starts on the reference's start spot? The stop pilot (bench/grids/cto-rl-v2-stopjump-pilot.yaml)
# and the spot-start pilot (bench/grids/cto-rl-v2-spotstart-pilot.yaml) never handed over from a far
# block, and from the spot itself jumped 1/20 and 0/20 at 0.2 m (the one-stage pilot, 0.4 m only,
# reached 39/40). This pilot fixes training resets at block x = 0 (`reset_x: 0.0`: the robot stands on
# the start spot, hand-over at reset), so every sample trains the jump; the approach is not trained.
# Everything else as the stop pilot: imitation v2 + residual + approach stop, the robust CTO v2 jump-up
# buffer (pass3), the aids without the distance curriculum (reset_x overrides it), LaikagoJumpUp-v1,
# seed 0, 2 M steps. Read it with `python -m bench.ctorl.tracking --x 0` (from the spot) per height;
# the sweep on paper 000's task (block x ~ U[0, 10]) is expected to fail beyond x = 0.
description: pilot, cto-rl (imitation v2 + residual + approach stop, CTO v2 buffer) trained only from the reference's start spot, LaikagoJumpUp-v1, seed 0 (issue 28)
envs: [LaikagoJumpUp-v1]
algos: [cto-rl]
seeds: [0]
timesteps: 2000000
preset: tuned
overrides:
  imitation: v2
  residual: true
  approach: stop
  reset_x: 0.0
  buffer: results/cto-v2/jump_up/pass3/curricular
  train_env_kwargs:
    success_end_steps: 10
    success_bonus: 20.0
    height_levels: 8
    height_start_level: 1
eval: {freq: 100000, episodes: 20}
test_episodes: 10
