# Best trial of Optuna study 'td3-BipedalWalker-v3' (bench tune). Train it with:
#   bench train --algo td3 --env BipedalWalker-v3 --hyperparams reports/seed001/tune/td3-BipedalWalker-v3/best.yaml
# 'hyperparams' = preset 'seed001' + the trial's fixed and sampled values.
study: td3-BipedalWalker-v3
algo: td3
env: BipedalWalker-v3
trial: 7
value: -73.84993433333334
objective: mean over the last 3 evaluations of the mean over seeds of the mean episode
  return (2 seed(s), deterministic evaluation)
timesteps: 30000
seeds: [0, 1]
preset: seed001
suite_version: 0.1.0
tuned: [gamma, learning_rate, tau]
hyperparams: {buffer_size: 300000, gamma: 0.9699375816820882, learning_rate: 1.120919981902854e-05,
  noise_type: normal, tau: 0.12249303502119357}
