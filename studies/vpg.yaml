# VPG search space (bench tune --algo vpg).  learning_rate is the policy's, vf_learning_rate the critic's.
algo: vpg
fixed: {}
space:
  learning_rate:    {type: float, low: 1.0e-5, high: 1.0e-2, log: true}
  vf_learning_rate: {type: float, low: 1.0e-4, high: 1.0e-2, log: true}
  gamma:            {type: float, low: 0.9, high: 0.9999}
  gae_lambda:       {type: float, low: 0.8, high: 1.0}
  n_steps:          {type: categorical, choices: [1000, 2000, 4000]}
  net_arch:         {type: categorical, choices: [[64, 64], [256, 256]]}
