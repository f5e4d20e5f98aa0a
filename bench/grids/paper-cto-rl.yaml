# Paper 000 (CTO-RL on Laikago; formerly grid seed000): CTO-RL (imitation of the CTO reference trajectories) against PPO without imitation
# on both Laikago tasks; success is swept over block heights by `bench evaluate --sweep`.
description: paper 000, CTO-RL on Laikago (CTO-RL vs PPO on LaikagoJumpUp-v0 and LaikagoHurdle-v0)
envs: [LaikagoJumpUp-v0, LaikagoHurdle-v0]
algos: [cto-rl, ppo]
seeds: 0-2
timesteps: 2000000
preset: tuned
test_episodes: 10
