# Best trial of Optuna study 'sac-BipedalWalker-v3' (bench tune). Train it with:
#   bench train --algo sac --env BipedalWalker-v3 --hyperparams reports/seed001/tune/sac-BipedalWalker-v3/best.yaml
# 'hyperparams' = preset 'seed001' + the trial's fixed and sampled values.
study: sac-BipedalWalker-v3
algo: sac
env: BipedalWalker-v3
trial: 6
value: -73.3368239
objective: mean over the last 3 evaluations of the mean over seeds of the mean episode
  return (2 seed(s), deterministic evaluation)
timesteps: 30000
seeds: [0, 1]
preset: seed001
suite_version: 0.1.0
tuned: [gamma, learning_rate, tau]
hyperparams: {buffer_size: 300000, gamma: 0.9188724983986604, learning_rate: 0.00859168042783541,
  tau: 0.0058702251635115235}
