# CrossQ search space (bench tune --algo crossq).  SAC's space without tau (CrossQ has no
# target network) and with its actor delay; tqc reuses sac.yaml, ppo-lstm ppo.yaml.
algo: crossq
fixed:
  buffer_size: 300000           # bounded so a trial's replay buffer stays small
space:
  learning_rate: {type: float, low: 1.0e-5, high: 3.0e-3, log: true}
  gamma:         {type: float, low: 0.9, high: 0.9999}
  batch_size:    {type: categorical, choices: [64, 128, 256, 512]}
  policy_delay:  {type: categorical, choices: [1, 2, 3]}
  net_arch:      {type: categorical, choices: [[64, 64], [256, 256], [400, 300]]}
