# Best trial of Optuna study 'ppo-BipedalWalker-v3' (bench tune). Train it with:
#   bench train --algo ppo --env BipedalWalker-v3 --hyperparams reports/seed001/tune/ppo-BipedalWalker-v3/best.yaml
# 'hyperparams' = preset 'seed001' + the trial's fixed and sampled values.
study: ppo-BipedalWalker-v3
algo: ppo
env: BipedalWalker-v3
trial: 14
value: 83.01332993333334
objective: mean over the last 3 evaluations of the mean over seeds of the mean episode
  return (2 seed(s), deterministic evaluation)
timesteps: 100000
seeds: [0, 1]
preset: seed001
suite_version: 0.1.0
tuned: [ent_coef, gae_lambda, gamma, learning_rate]
hyperparams: {ent_coef: 2.25056977885375e-06, gae_lambda: 0.8640789471141052, gamma: 0.9911445618719762,
  learning_rate: 0.0011707808386741986}
