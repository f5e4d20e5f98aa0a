# Preset "tuned" (the default): the strongest public settings per (algorithm, env).
#
# Layering: each algorithm's class defaults (SB3 / sb3-contrib / bench.algos.vpg)
# <- `algos.<algo>` here (every env) <- `envs.<env>.<algo>` here <- --hyperparams FILE
# <- --set key=value.  Keys are the algorithm's constructor arguments plus the
# suite keys documented in bench/config/schema.py (n_envs, normalize, norm_reward, policy,
# net_arch, activation_fn, log_std_init, ortho_init, learning_rate_schedule,
# noise_type, noise_std).
#
# Sources:
#   [zoo]  DLR-RM/rl-baselines3-zoo, hyperparams/{ppo,a2c,sac,td3,trpo,tqc,crossq,ppo_lstm}.yml at commit
#          22e3ff2 (2026-04-23): the "-v4" MuJoCo entries (tuned there) applied to v5,
#          which has the same dynamics and observation; BipedalWalker-v3 entries as is.
#          Zoo's `lin_X` becomes learning_rate X with learning_rate_schedule linear.
#          Zoo's `ppo_lstm` is our `ppo-lstm`; policy MlpLstmPolicy is its registry default.
#          Zoo's `n_timesteps` (the budget) is not a hyperparameter here: pass --timesteps.
#   [su]   OpenAI Spinning Up, spinup/algos/pytorch/vpg/vpg.py defaults: 4000 steps per
#          epoch, pi_lr 3e-4, vf_lr 1e-3, 80 value iterations, gamma 0.99, lambda 0.97,
#          MLP (64, 64) tanh, log-std init -0.5 (core.MLPActorCritic defaults), value targets
#          = rewards-to-go (VPGBuffer.finish_path); bench/algos/vpg.py lists what differs.
description: strongest public settings per pair, with sources (rl-baselines3-zoo, Spinning Up)

algos:
  vpg: {}          # the class defaults are Spinning Up's [su]
  trpo: {}
  ppo: {}
  a2c: {}
  sac: {}
  tqc: {}
  crossq: {}
  ppo-lstm: {}
  td3:
    noise_type: normal     # [zoo] all MuJoCo/Box2D TD3 entries
    noise_std: 0.1

_trpo_mujoco: &trpo_mujoco     # [zoo] trpo.yml HalfCheetahBulletEnv-v0 defaults, reused for *-v4
  normalize: true
  n_envs: 2
  batch_size: 128
  n_steps: 1024
  gamma: 0.99
  gae_lambda: 0.95
  sub_sampling_factor: 1
  cg_max_steps: 25
  cg_damping: 0.1
  n_critic_updates: 20
  learning_rate: 1.0e-3

_crossq_mujoco: &crossq_mujoco   # [zoo] crossq.yml HalfCheetah-v4 (&mujoco-defaults), for every *-v4
  buffer_size: 1000000
  learning_rate: 1.0e-3
  learning_starts: 5000
  policy_delay: 3
  net_arch: {pi: [256, 256], qf: [2048, 2048]}

_td3_mujoco: &td3_mujoco         # [zoo] td3.yml HalfCheetah-v4 (&mujoco-defaults)
  learning_starts: 10000
  noise_type: normal
  noise_std: 0.1
  train_freq: 1
  gradient_steps: 1
  learning_rate: 1.0e-3
  batch_size: 256
  net_arch: [400, 300]

envs:
  BipedalWalker-v3:
    ppo:                        # [zoo] ppo.yml BipedalWalker-v3
      normalize: true
      n_envs: 32
      n_steps: 2048
      batch_size: 64
      gae_lambda: 0.95
      gamma: 0.999
      n_epochs: 10
      ent_coef: 0.0
      learning_rate: 3.0e-4
      clip_range: 0.18
    a2c:                        # [zoo] a2c.yml BipedalWalker-v3
      normalize: true
      n_envs: 16
      ent_coef: 0.0
      max_grad_norm: 0.5
      n_steps: 8
      gae_lambda: 0.9
      vf_coef: 0.4
      gamma: 0.99
      use_rms_prop: true
      normalize_advantage: false
      learning_rate: 0.00096
      learning_rate_schedule: linear
      use_sde: true
      log_std_init: -2.0
      ortho_init: false
    sac:                        # [zoo] sac.yml BipedalWalker-v3
      learning_rate: 7.3e-4
      buffer_size: 300000
      batch_size: 256
      ent_coef: auto
      gamma: 0.98
      tau: 0.02
      train_freq: 64
      gradient_steps: 64
      learning_starts: 10000
      use_sde: true
      log_std_init: -3.0
      net_arch: [400, 300]
    td3:                        # [zoo] td3.yml BipedalWalker-v3
      gamma: 0.98
      buffer_size: 200000
      learning_starts: 10000
      noise_type: normal
      noise_std: 0.1
      gradient_steps: 1
      train_freq: 1
      learning_rate: 1.0e-3
      net_arch: [400, 300]
    trpo: *trpo_mujoco          # [zoo] trpo.yml BipedalWalker-v3 (<<: *mujoco-defaults)
    tqc:                        # [zoo] tqc.yml BipedalWalker-v3
      learning_rate: 7.3e-4
      buffer_size: 300000
      batch_size: 256
      ent_coef: auto
      gamma: 0.98
      tau: 0.02
      train_freq: 64
      gradient_steps: 64
      learning_starts: 10000
      use_sde: true
      log_std_init: -3.0
      net_arch: [400, 300]
    crossq:                     # [zoo] crossq.yml BipedalWalker-v3
      buffer_size: 300000
      gamma: 0.98
      learning_starts: 10000
      net_arch: {pi: [256, 256], qf: [1024, 1024]}
    ppo-lstm:                   # [zoo] ppo_lstm.yml BipedalWalker-v3, but lstm_hidden_size 64 is not a
      normalize: true           # suite key: the class default 256 is used (enable_critic_lstm: default)
      n_envs: 32
      n_steps: 256
      batch_size: 256
      gae_lambda: 0.95
      gamma: 0.999
      n_epochs: 10
      ent_coef: 0.0
      learning_rate: 3.0e-4
      clip_range: 0.18
      ortho_init: false
      activation_fn: relu
      net_arch: {pi: [64], vf: [64]}

  HalfCheetah-v5:
    ppo: &ppo_halfcheetah       # [zoo] ppo.yml HalfCheetah-v4 (= ppo_lstm.yml HalfCheetah-v4)
      normalize: true
      n_envs: 1
      batch_size: 64
      n_steps: 512
      gamma: 0.98
      learning_rate: 2.0633e-05
      ent_coef: 0.000401762
      clip_range: 0.1
      n_epochs: 20
      gae_lambda: 0.92
      max_grad_norm: 0.8
      vf_coef: 0.58096
      log_std_init: -2.0
      ortho_init: false
      activation_fn: relu
      net_arch: {pi: [256, 256], vf: [256, 256]}
    a2c: {normalize: true}      # [zoo] a2c.yml HalfCheetah-v4
    sac: {learning_starts: 10000}   # [zoo] sac.yml HalfCheetah-v4
    td3: *td3_mujoco
    trpo:                       # [zoo] trpo.yml HalfCheetah-v4
      <<: *trpo_mujoco
      target_kl: 0.04
    tqc: {learning_starts: 10000}   # [zoo] tqc.yml HalfCheetah-v4
    crossq: *crossq_mujoco
    ppo-lstm: *ppo_halfcheetah

  Hopper-v5:
    ppo: &ppo_hopper            # [zoo] ppo.yml Hopper-v4 (= ppo_lstm.yml Hopper-v4)
      normalize: true
      n_envs: 1
      batch_size: 32
      n_steps: 512
      gamma: 0.999
      learning_rate: 9.80828e-05
      ent_coef: 0.00229519
      clip_range: 0.2
      n_epochs: 5
      gae_lambda: 0.99
      max_grad_norm: 0.7
      vf_coef: 0.835671
      log_std_init: -2.0
      ortho_init: false
      activation_fn: relu
      net_arch: {pi: [256, 256], vf: [256, 256]}
    a2c: {normalize: true}
    sac: {learning_starts: 10000}
    td3: *td3_mujoco
    trpo: *trpo_mujoco
    tqc:                        # [zoo] tqc.yml Hopper-v4
      learning_starts: 10000
      top_quantiles_to_drop_per_net: 5
    crossq: *crossq_mujoco
    ppo-lstm: *ppo_hopper

  Walker2d-v5:
    ppo: &ppo_walker2d          # [zoo] ppo.yml Walker2d-v4 (= ppo_lstm.yml Walker2d-v4)
      normalize: true
      n_envs: 1
      batch_size: 32
      n_steps: 512
      gamma: 0.99
      learning_rate: 5.05041e-05
      ent_coef: 0.000585045
      clip_range: 0.1
      n_epochs: 20
      gae_lambda: 0.95
      max_grad_norm: 1.0
      vf_coef: 0.871923
    a2c: {normalize: true}
    sac: {learning_starts: 10000}
    td3: *td3_mujoco
    trpo: *trpo_mujoco
    tqc: {learning_starts: 10000}
    crossq: *crossq_mujoco
    ppo-lstm: *ppo_walker2d

  # Issue 30: the rest of zoo's MuJoCo set. Every entry [zoo] <algo>.yml <Env>-v4 (ppo and
  # ppo_lstm.yml agree on all three envs); vpg has no public tuned setting for them (Spinning Up's
  # defaults, the class's, apply). The v4 -> v5 caveat above holds (Ant-v5 also adds the contact
  # forces to the observation by default).
  Ant-v5:
    ppo: &ppo_ant {normalize: true}
    ppo-lstm: *ppo_ant
    a2c: {normalize: true}
    sac: {learning_starts: 10000}
    td3: *td3_mujoco
    trpo: *trpo_mujoco
    tqc: {learning_starts: 10000}
    crossq: *crossq_mujoco

  Humanoid-v5:
    ppo: &ppo_humanoid
      normalize: true
      n_envs: 1
      batch_size: 256
      n_steps: 512
      gamma: 0.95
      learning_rate: 3.56987e-05
      ent_coef: 0.00238306
      clip_range: 0.3
      n_epochs: 5
      gae_lambda: 0.9
      max_grad_norm: 2.0
      vf_coef: 0.431892
      log_std_init: -2.0
      ortho_init: false
      activation_fn: relu
      net_arch: {pi: [256, 256], vf: [256, 256]}
    ppo-lstm: *ppo_humanoid
    a2c: {normalize: true}
    sac: {learning_starts: 10000}
    td3: *td3_mujoco
    trpo: *trpo_mujoco
    tqc: {learning_starts: 10000}
    crossq: *crossq_mujoco

  Swimmer-v5:
    ppo: &ppo_swimmer
      normalize: true
      gamma: 0.9999
      n_envs: 4
      n_steps: 1024
      batch_size: 256
      learning_rate: 6.0e-4
      gae_lambda: 0.98
    ppo-lstm: *ppo_swimmer
    a2c: {normalize: true, gamma: 0.9999}
    sac: {learning_starts: 10000, gamma: 0.999}
    td3:
      <<: *td3_mujoco
      gamma: 0.9999
    trpo:
      <<: *trpo_mujoco
      gamma: 0.9999
    tqc: {learning_starts: 10000, gamma: 0.999}
    crossq:
      <<: *crossq_mujoco
      gamma: 0.999
  # Laikago (paper 000): CTO-RL and its baseline share one PPO setting per env (bench/ctorl,
  # reports/cto-rl/throughput.md). Legged-robot PPO as in legged_gym / rsl_rl (4 minibatches,
  # 5 epochs, gamma 0.99, lambda 0.95, ELU MLP) scaled to a CPU: 16 envs x 256 steps = 4096 per
  # update; zoo MuJoCo practice for the rest (normalised observations and rewards, lr 3e-4).
  # log_std_init -1 (std 0.37 in action units, i.e. 0.2-0.4 rad) instead of SB3's 1.0, which
  # saturates the [-1, 1] joint targets at the start.
  LaikagoJumpUp-v0:
    ppo: &ppo_laikago
      normalize: true
      n_envs: 16
      n_steps: 256
      batch_size: 1024
      n_epochs: 5
      gamma: 0.99
      gae_lambda: 0.95
      learning_rate: 3.0e-4
      clip_range: 0.2
      ent_coef: 0.0
      max_grad_norm: 1.0
      net_arch: {pi: [128, 128], vf: [128, 128]}
      activation_fn: elu
      log_std_init: -1.0
    cto-rl: *ppo_laikago          # + the wrapper's defaults (bench/ctorl HYPERPARAMS)
  LaikagoHurdle-v0:
    ppo: *ppo_laikago
    cto-rl: *ppo_laikago
  # v1 (5 ms physics, the same 30 ms control step and 18 s horizon): v0's setting unchanged, for
  # both methods. Training aids are not part of the preset: grids pass them to both methods as
  # train_env_kwargs (e.g. bench/grids/cto-rl-v2-pilot.yaml), and evaluation envs never get them.
  LaikagoJumpUp-v1:
    ppo: *ppo_laikago
    cto-rl: *ppo_laikago
  LaikagoHurdle-v1:
    ppo: *ppo_laikago
    cto-rl: *ppo_laikago
