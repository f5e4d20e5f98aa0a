# Preset "paper-tpe" (old name seed001, still accepted): Table 1 of paper 001 (TPE-optimised
# hyperparameters on BipedalWalker-v3), exactly as printed there.  Everything not in the table keeps
# the SB3 class default, which is what that study tuned on top of.
description: paper 001 Table 1, TPE optimum on BipedalWalker-v3 (lr, gamma, gae_lambda, ent_coef, tau)

envs:
  BipedalWalker-v3:
    ppo:
      learning_rate: 8.27e-4
      gamma: 0.96979
      gae_lambda: 0.92680
      ent_coef: 1.99e-5
    a2c:
      learning_rate: 5.64e-4
      gamma: 0.96685
      gae_lambda: 0.91653
      ent_coef: 1.04e-4
    sac:
      learning_rate: 2.52e-3
      gamma: 0.96667
      tau: 1.68e-1
    td3:
      learning_rate: 9.78e-4
      gamma: 0.97857
      tau: 4.88e-2
      # Not in Table 1: paper 001 does not say which exploration noise TD3 used.  SB3's
      # class default is none at all (TD3 would explore only through its initial random
      # steps); a reader assumes TD3 as published and as rl-baselines3-zoo runs it on
      # BipedalWalker-v3: Gaussian action noise, std 0.1 of the action range.
      noise_type: normal
      noise_std: 0.1
