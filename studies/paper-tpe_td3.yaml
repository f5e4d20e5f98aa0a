# Paper 001's search space for TD3 on BipedalWalker-v3 (bench tune --algo td3 --space paper-tpe_td3; old name seed001_td3):
# exactly the hyperparameters paper 001 tuned (learning rate, discount, Polyak tau); everything else
# comes from the preset (--preset paper-tpe: SB3 class defaults, Gaussian action noise 0.1).
# Paper 001 gives no ranges; these are the customary ones, and they contain paper 001's optimum
# (Table 1: tau 0.168 for SAC, 0.0488 for TD3). The replay buffer is bounded at 300 000 transitions
# (a trial trains far fewer steps, so nothing is dropped).
algo: td3
replace: true
fixed:
  buffer_size: 300000
space:
  learning_rate: {type: float, low: 1.0e-5, high: 1.0e-2, log: true}
  gamma:         {type: float, low: 0.9, high: 0.9999}
  tau:           {type: float, low: 1.0e-3, high: 0.3, log: true}
