# Preset "paper-pg" (old name seed002, still accepted): Tables 1-3 of paper 002 (TensorForce agents
# on MuJoCo HalfCheetah, Hopper, Walker2d), translated to the closest SB3 settings.
#
# Translation (TensorForce -> SB3), written down once for all three envs:
#   network [64, tanh, 64, tanh, linear]  -> net_arch pi [64, 64], activation_fn tanh
#   baseline_network [32, 32]             -> net_arch vf [32, 32]
#   discount 0.99                         -> gamma 0.99
#   memory_capacity 5000 timesteps, batch/update every 20 (VPG, TRPO) or 10 (PPO)
#       episodes                          -> n_steps 5000: SB3 collects fixed-length
#       rollouts, and TensorForce's memory never holds more than 5000 timesteps, so
#       the batch is at most 5000 steps (Hopper/Walker2d episodes are short early on).
#   advantage: TensorForce's baseline-subtracted Monte-Carlo returns -> gae_lambda 1.0
#   VPG   learning_rate 2e-2 (Adam)       -> learning_rate 0.02 (policy optimiser)
#         baseline_optimizer Adam 1e-3, num_steps 5 -> vf_learning_rate 1e-3, vf_iters 5
#   TRPO  learning_rate 0.01 = TensorForce's KL bound per update -> target_kl 0.01
#         baseline None -> sb3-contrib TRPO always learns a critic; with gae_lambda 1.0
#         it only subtracts V(s) from Monte-Carlo returns (closest available)
#   PPO   step_optimizer Adam 1e-3, optimization_steps 50 on 10 % subsamples (TensorForce
#         PPO's default subsampling_fraction 0.1) -> learning_rate 1e-3, batch_size 500,
#         n_epochs 5 (= 10 minibatches x 5 epochs = 50 gradient steps per update);
#         baseline Adam 1e-3 shares SB3's single optimiser (same rate 1e-3)
description: paper 002 Tables 1-3 (TensorForce VPG/TRPO/PPO) translated to SB3

_anchors:   # YAML anchors only; the preset applies to the envs listed below
  vpg: &vpg002
    net_arch: {pi: [64, 64], vf: [32, 32]}
    activation_fn: tanh
    gamma: 0.99
    gae_lambda: 1.0
    n_steps: 5000
    learning_rate: 0.02
    vf_learning_rate: 1.0e-3
    vf_iters: 5
  trpo: &trpo002
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    gamma: 0.99
    gae_lambda: 1.0
    n_steps: 5000
    target_kl: 0.01
  ppo: &ppo002
    net_arch: {pi: [64, 64], vf: [32, 32]}
    activation_fn: tanh
    gamma: 0.99
    gae_lambda: 1.0
    n_steps: 5000
    learning_rate: 1.0e-3
    batch_size: 500
    n_epochs: 5

# The preset is defined for these envs only (the seed's experiments).
envs:
  HalfCheetah-v5: {vpg: *vpg002, trpo: *trpo002, ppo: *ppo002}
  Hopper-v5: {vpg: *vpg002, trpo: *trpo002, ppo: *ppo002}
  Walker2d-v5: {vpg: *vpg002, trpo: *trpo002, ppo: *ppo002}
