# Paper 001's search space for A2C on BipedalWalker-v3 (bench tune --algo a2c --space paper-tpe_a2c; old name seed001_a2c):
# exactly the hyperparameters paper 001 tuned (learning rate, discount, GAE lambda, entropy
# coefficient); everything else comes from the preset (--preset paper-tpe: SB3 class defaults).
# Paper 001 gives no ranges; these are the customary ones (rl-baselines3-zoo's for PPO/A2C), and
# they contain paper 001's optimum (Table 1).
algo: a2c
replace: true
space:
  learning_rate: {type: float, low: 1.0e-5, high: 1.0e-2, log: true}
  gamma:         {type: float, low: 0.9, high: 0.9999}
  gae_lambda:    {type: float, low: 0.8, high: 1.0}
  ent_coef:      {type: float, low: 1.0e-8, high: 1.0e-1, log: true}
