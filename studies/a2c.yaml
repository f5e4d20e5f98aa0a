# A2C search space (bench tune --algo a2c).  Paper 001 tuned lr, gamma, GAE lambda, entropy coef.
algo: a2c
fixed: {}
space:
  learning_rate: {type: float, low: 1.0e-5, high: 3.0e-3, log: true}
  gamma:         {type: float, low: 0.9, high: 0.9999}
  gae_lambda:    {type: float, low: 0.8, high: 1.0}
  ent_coef:      {type: float, low: 1.0e-8, high: 1.0e-1, log: true}
  n_steps:       {type: categorical, choices: [5, 8, 16, 32, 64, 128]}
  net_arch:      {type: categorical, choices: [[64, 64], [256, 256]]}
