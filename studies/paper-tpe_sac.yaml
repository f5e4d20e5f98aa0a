# Paper 001's search space for SAC on BipedalWalker-v3 (bench tune --algo sac --space paper-tpe_sac; old name seed001_sac):
# exactly the hyperparameters paper 001 tuned (learning rate, discount, Polyak tau); everything else
# comes from the preset (--preset paper-tpe: SB3 class defaults).
# Paper 001 gives no ranges; these are the customary ones, and they contain paper 001's optimum
# (Table 1: tau 0.168 for SAC, 0.0488 for TD3). The replay buffer is bounded at 300 000 transitions
# (a trial trains far fewer steps, so nothing is dropped).
algo: sac
replace: true
fixed:
  buffer_size: 300000
space:
  learning_rate: {type: float, low: 1.0e-5, high: 1.0e-2, log: true}
  gamma:         {type: float, low: 0.9, high: 0.9999}
  tau:           {type: float, low: 1.0e-3, high: 0.3, log: true}
