# CTO-RL search space (bench tune --algo cto-rl --env LaikagoJumpUp-v1), for the imitation v2
# wrapper (bench/ctorl/imitation_v2.py, the default for new runs). The PPO structure (16 envs x 256
# steps, 4 minibatches, 5 epochs, 128x128 ELU) stays at the tuned preset's Laikago setting shared
# with the ppo baseline; searched are the imitation weight, v2's hand-over window, early-termination
# bounds, kernel calibration (the kernel's value at the reference's mean frame-to-frame error) and
# task-reward bound, the two options, and PPO's learning rate and entropy coefficient. v1's fixed
# kernel scales (k_pose, ...) are v1 options: tune them with `--set imitation=v1` and your own space.
algo: cto-rl
fixed: {}
space:
  w_imi:          {type: float, low: 0.0, high: 1.0}
  start_tol:      {type: float, low: 0.02, high: 0.3, log: true}
  handover:       {type: int, low: 0, high: 20}
  et_dist:        {type: float, low: 0.1, high: 1.0, log: true}
  et_rot:         {type: float, low: 0.2, high: 1.6, log: true}
  kernel_at_step: {type: float, low: 0.1, high: 0.9}
  task_bound:     {type: float, low: 0.1, high: 10.0, log: true}
  rsi:            {type: categorical, choices: [false, true]}
  residual:       {type: categorical, choices: [false, true]}
  learning_rate:  {type: float, low: 1.0e-4, high: 1.0e-3, log: true}
  ent_coef:       {type: float, low: 1.0e-8, high: 1.0e-2, log: true}
