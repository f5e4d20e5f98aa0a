# TRPO search space (bench tune --algo trpo).  learning_rate is the critic's (the policy step is the trust region).
algo: trpo
fixed: {}
space:
  learning_rate: {type: float, low: 1.0e-5, high: 1.0e-2, log: true}
  gamma:         {type: float, low: 0.9, high: 0.9999}
  gae_lambda:    {type: float, low: 0.8, high: 1.0}
  target_kl:     {type: float, low: 1.0e-3, high: 1.0e-1, log: true}
  n_steps:       {type: categorical, choices: [256, 512, 1024, 2048]}
  batch_size:    {type: categorical, choices: [32, 64, 128, 256], at_most: n_steps * n_envs}
  net_arch:      {type: categorical, choices: [[64, 64], [256, 256]]}
