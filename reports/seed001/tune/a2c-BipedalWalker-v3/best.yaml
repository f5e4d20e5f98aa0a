# Best trial of Optuna study 'a2c-BipedalWalker-v3' (bench tune). Train it with:
#   bench train --algo a2c --env BipedalWalker-v3 --hyperparams reports/seed001/tune/a2c-BipedalWalker-v3/best.yaml
# 'hyperparams' = preset 'seed001' + the trial's fixed and sampled values.
study: a2c-BipedalWalker-v3
algo: a2c
env: BipedalWalker-v3
trial: 9
value: -65.63738866666667
objective: mean over the last 3 evaluations of the mean over seeds of the mean episode
  return (2 seed(s), deterministic evaluation)
timesteps: 100000
seeds: [0, 1]
preset: seed001
suite_version: 0.1.0
tuned: [ent_coef, gae_lambda, gamma, learning_rate]
hyperparams: {ent_coef: 3.497566346808548e-05, gae_lambda: 0.8677405729495273, gamma: 0.9184070676591516,
  learning_rate: 2.883712280220867e-05}
