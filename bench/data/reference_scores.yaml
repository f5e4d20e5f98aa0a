# Normalisation used by `bench report`:
#     normalised score = (return - random) / (reference - random)
# so a uniformly random policy scores 0 and the named reference return scores 1.
#
# reference: one public mean final return per environment, all from ONE source and
#   ONE algorithm so that the scale means the same thing on every task:
#   rl-baselines3-zoo benchmark.md, TD3 (1M steps, one trained agent evaluated for
#   about 150k steps), as copied into the team notes shared/reference-results.md.  The zoo ran
#   the MuJoCo v3 environments; we run v5, so 1.0 means "about the zoo's TD3", not an
#   exact target.  BipedalWalker-v3's TD3 306.0 is close to Gymnasium's "solved"
#   threshold of 300.
# random: measured here with `nice python scripts/random_scores.py --episodes 100
#   --seed 0` (scripts/random_scores.py): 100 episodes of uniformly random actions
#   (action_space.sample(), action space seeded 0), episode i reset with seed=i, default
#   TimeLimit, gymnasium 1.4.0, mujoco 4.0, box2d; mean undiscounted return (s.e. in the note).
#
# Ant-v5, Humanoid-v5, Swimmer-v5 (issue 30): the same source and algorithm (zoo benchmark.md at
#   DLR-RM/rl-baselines3-zoo commit 22e3ff2, file last changed 61a0d13; TD3 on the v3 envs; Humanoid's
#   agent trained for 2M steps, the others 1M). None is missing; the v3 -> v5 caveat above holds
#   (Ant-v5 puts the contact forces in its observation and reward by default, as v3 did and v4 did
#   not). Other sources, not used (one source, one algorithm): Spinning Up shows Ant and Swimmer
#   (v2, 3M steps) as plots only, no table, and no Humanoid; CleanRL publishes per-seed model cards
#   for the v4 envs (e.g. TD3 Ant-v4) under its own evaluation protocol.
#   random: measured as above (`--env Swimmer-v5 --env Humanoid-v5 --env Ant-v5`).
#
# An environment missing here (e.g. the Laikago tasks, judged by success rate) still gets
# learning curves and test-episode tables, but is left out of the normalised aggregates.
# Lookup is by exact id, then by the id without its -vN suffix (Hopper-v4 uses Hopper-v5's row).
schema: 1
envs:
  Hopper-v5:
    random: 16.67
    random_note: "100 random episodes, std 17.69, s.e. 1.77"
    reference: 3606.0
    reference_source: "rl-baselines3-zoo benchmark.md, TD3, Hopper-v3, 1M steps (reference-results.md)"
  HalfCheetah-v5:
    random: -282.49
    random_note: "100 random episodes, std 72.63, s.e. 7.26"
    reference: 9656.0
    reference_source: "rl-baselines3-zoo benchmark.md, TD3, HalfCheetah-v3, 1M steps (reference-results.md)"
  Walker2d-v5:
    random: 1.77
    random_note: "100 random episodes, std 7.78, s.e. 0.78"
    reference: 4718.0
    reference_source: "rl-baselines3-zoo benchmark.md, TD3, Walker2d-v3, 1M steps (reference-results.md)"
  BipedalWalker-v3:
    random: -102.82
    random_note: "100 random episodes, std 14.60, s.e. 1.46"
    reference: 306.0
    reference_source: "rl-baselines3-zoo benchmark.md, TD3, BipedalWalker-v3, 1M steps (reference-results.md)"
  Ant-v5:
    random: -48.05
    random_note: "100 random episodes, std 83.43, s.e. 8.34"
    reference: 5813.0
    reference_source: "rl-baselines3-zoo benchmark.md, TD3, Ant-v3, 1M steps"
  Humanoid-v5:
    random: 112.60
    random_note: "100 random episodes, std 36.49, s.e. 3.65"
    reference: 5567.0
    reference_source: "rl-baselines3-zoo benchmark.md, TD3, Humanoid-v3, 2M steps"
  Swimmer-v5:
    random: 0.80
    random_note: "100 random episodes, std 9.30, s.e. 0.93"
    reference: 359.0
    reference_source: "rl-baselines3-zoo benchmark.md, TD3, Swimmer-v3, 1M steps"
