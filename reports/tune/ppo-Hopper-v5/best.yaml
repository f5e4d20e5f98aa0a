# Best trial of Optuna study 'ppo-Hopper-v5' (bench tune). Train it with:
#   bench train --algo ppo --env Hopper-v5 --hyperparams reports/tune/ppo-Hopper-v5/best.yaml
# 'hyperparams' = preset 'tuned' + the trial's fixed and sampled values.
study: ppo-Hopper-v5
algo: ppo
env: Hopper-v5
trial: 13
value: 606.6644718333336
objective: mean over the last 3 evaluations of the mean over seeds of the mean episode
  return (2 seed(s), deterministic evaluation)
timesteps: 15000
seeds: [0, 1]
preset: tuned
suite_version: 0.1.0
tuned: [batch_size, ent_coef, gae_lambda, gamma, learning_rate, n_steps]
hyperparams:
  activation_fn: relu
  batch_size: 256
  ent_coef: 0.0002773604154718074
  gae_lambda: 0.8828445112227145
  gamma: 0.97143042325317
  learning_rate: 0.0022163226951002167
  log_std_init: -2.0
  max_grad_norm: 0.7
  n_epochs: 5
  n_steps: 512
  net_arch: [64, 64]
  normalize: true
  ortho_init: false
  vf_coef: 0.835671
