# SAC search space (bench tune --algo sac).  Paper 001 tuned lr, gamma, Polyak tau.
algo: sac
fixed:
  buffer_size: 300000           # bounded so a trial's replay buffer stays small
space:
  learning_rate: {type: float, low: 1.0e-5, high: 3.0e-3, log: true}
  gamma:         {type: float, low: 0.9, high: 0.9999}
  tau:           {type: float, low: 1.0e-3, high: 0.2, log: true}
  batch_size:    {type: categorical, choices: [64, 128, 256, 512]}
  net_arch:      {type: categorical, choices: [[64, 64], [256, 256], [400, 300]]}
