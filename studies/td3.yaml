# TD3 search space (bench tune --algo td3).  Paper 001 tuned lr, gamma, Polyak tau.
algo: td3
fixed:
  buffer_size: 300000
  noise_type: normal
space:
  learning_rate: {type: float, low: 1.0e-5, high: 3.0e-3, log: true}
  gamma:         {type: float, low: 0.9, high: 0.9999}
  tau:           {type: float, low: 1.0e-3, high: 0.2, log: true}
  batch_size:    {type: categorical, choices: [64, 128, 256, 512]}
  noise_std:     {type: float, low: 0.05, high: 0.5}
  net_arch:      {type: categorical, choices: [[64, 64], [256, 256], [400, 300]]}
