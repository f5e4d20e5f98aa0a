# Issue 28's residual-scale pilot. Measured (results/cto-rl-v2/noise-gate/, `python -m bench.ctorl.tracking
# --open-loop --action-noise SIGMA` from the spot): the pass3 references, replayed through the residual
# wrapper with zero policy action, succeed from nearly every noisy start, but N(0, 0.37) on each action
# (PPO's initial exploration noise at log_std_init -1) leaves almost none, so every earlier residual pilot
# explored where the reference never succeeds. Here the policy's action is scaled by 0.1 while the
# reference runs (`residual_scale: 0.1`, exploration std ~0.037 there; the approach keeps the full
# action), and heights are U[0, 0.4] at every reset (no height levels, which moved a failing env down).
# Two variants, each into its own --out, run side by side:
#   spot: every training episode on the reference's start spot (`reset_x: 0.0`; the fixed-spot pilot,
#         bench/grids/cto-rl-v2-spotfixed-pilot.yaml, with these two changes): can the jumps be learned?
#         Read with `python -m bench.ctorl.tracking --x 0` per height.
#   task: the block-distance curriculum from the spot (`x_curriculum: [0.0, 0.02]`; the spot-start pilot,
#         bench/grids/cto-rl-v2-spotstart-pilot.yaml, with these two changes): the candidate campaign recipe,
#         read with the sweep on paper 000's task (`bench evaluate --sweep height=0:0.4:0.05 --episodes 40`).
#   approach, approach-loose (second round, after spot jumped 20/20 at 0.2 and 0.4 m at 1 M steps and task never
#         handed over from 0.3 m or farther: it runs to the spot at 1.5-2 m/s and overshoots): task with no task
#         reward while approaching (`approach_task: false`, only w_imi r_app, whose distance kernel is 3 m long,
#         `stop_scale: 3.0`); approach-loose also hands over 0.2 m and 0.5 m/s off the spot (`stop_tol`, `stop_speed`).
#   approach-bonus, approach-bonus-loose (third round, after approach and approach-loose stopped 0.5-0.9 m short of
#         the spot or walked away from it: the gate-shaped approach reward pays less near the spot than 0.7 m
#         short unless the robot is at rest in frame 0's pose): the same two with `stop_shape: bonus`.
#   bench grid --grid cto-rl-v2-resscale-pilot --variant spot --workers 1 --out <runs>/pilot-resscale-spot
description: pilot, cto-rl (imitation v2 + residual scaled 0.1 + approach stop, CTO v2 buffer, heights U[0, 0.4]), LaikagoJumpUp-v1, seed 0 (issue 28)
envs: [LaikagoJumpUp-v1]
algos: [cto-rl]
seeds: [0]
timesteps: 2000000
preset: tuned
eval: {freq: 100000, episodes: 20}
test_episodes: 10
variants:
  spot:
    overrides:
      imitation: v2
      residual: true
      residual_scale: 0.1
      approach: stop
      reset_x: 0.0
      buffer: results/cto-v2/jump_up/pass3/curricular
      train_env_kwargs: {success_end_steps: 10, success_bonus: 20.0}
  task:
    overrides:
      imitation: v2
      residual: true
      residual_scale: 0.1
      approach: stop
      buffer: results/cto-v2/jump_up/pass3/curricular
      train_env_kwargs: {success_end_steps: 10, success_bonus: 20.0, x_curriculum: [0.0, 0.02]}
  approach:
    overrides:
      imitation: v2
      residual: true
      residual_scale: 0.1
      approach: stop
      approach_task: false
      stop_scale: 3.0
      buffer: results/cto-v2/jump_up/pass3/curricular
      train_env_kwargs: {success_end_steps: 10, success_bonus: 20.0, x_curriculum: [0.0, 0.02]}
  approach-loose:
    overrides:
      imitation: v2
      residual: true
      residual_scale: 0.1
      approach: stop
      approach_task: false
      stop_scale: 3.0
      stop_tol: 0.2
      stop_speed: 0.5
      buffer: results/cto-v2/jump_up/pass3/curricular
      train_env_kwargs: {success_end_steps: 10, success_bonus: 20.0, x_curriculum: [0.0, 0.02]}
  approach-bonus:
    overrides:
      imitation: v2
      residual: true
      residual_scale: 0.1
      approach: stop
      approach_task: false
      stop_scale: 3.0
      stop_shape: bonus
      buffer: results/cto-v2/jump_up/pass3/curricular
      train_env_kwargs: {success_end_steps: 10, success_bonus: 20.0, x_curriculum: [0.0, 0.02]}
  approach-bonus-loose:
    overrides:
      imitation: v2
      residual: true
      residual_scale: 0.1
      approach: stop
      approach_task: false
      stop_scale: 3.0
      stop_tol: 0.2
      stop_speed: 0.5
      stop_shape: bonus
      buffer: results/cto-v2/jump_up/pass3/curricular
      train_env_kwargs: {success_end_steps: 10, success_bonus: 20.0, x_curriculum: [0.0, 0.02]}
