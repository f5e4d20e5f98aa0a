# The CTO-RL campaign (issue 9, paper 000's method on the v0 tasks): both Laikago tasks x {cto-rl, ppo}
# x seeds 0-2 at 1 M env steps per run, periodic evaluation every 100 000 steps, 10 test episodes per
# final model. Reproduces the committed results/cto-rl/campaign/ (its grid.json records grid seed000
# with --timesteps 1000000 --eval-freq 100000: these cells) and its tables reports/cto-rl/campaign/.
# A rerun trains the same runs into a fresh --out (every hyperparameter the committed manifests record
# is what this file resolves: tests/grid/test_campaigns.py); the committed cto-rl folders predate the
# imitation keys added since, so `bench grid` refuses to continue them in place (other hyperparameters).
# `bench grid` orders cells env > algo > seed; the campaign ran seed by seed, so that each seed's
# comparable pairs (jump-up cto-rl and ppo, then hurdle) train side by side on the 2 workers first:
#   bench grid --grid cto-rl-campaign --seeds 0 --workers 2 --out runs/cto-rl/campaign --report-dir runs/cto-rl/campaign/tables
#   then the same with --seeds 1, then without --seeds (trains seed 2, writes the tables over every cell);
#   the committed run had --out results/cto-rl/campaign --report-dir reports/cto-rl/campaign.
# Rerun the same command to resume. The analysis, 40 episodes per height, run and seed (episode seeds
# 1 000 000+i, the same for every run): reports/cto-rl/seeds012/ comes from
#   bench evaluate --runs results/cto-rl/campaign --sweep height=0:0.4:0.05 --episodes 40 --workers 2 --report-dir reports/cto-rl/seeds012/evaluate --quiet
#   bench report --runs results/cto-rl/campaign --episodes-table reports/cto-rl/seeds012/evaluate/episodes.csv --report-dir reports/cto-rl/seeds012/report
#   python -m bench.ctorl.curves --runs results/cto-rl/campaign --out reports/cto-rl/seeds012/curves
# and reports/cto-rl/seed0/ from the same three (under reports/cto-rl/seed0/) when only the seed-0 cells
# were trained, plus the speed to success:
#   python -m bench.ctorl.speed --runs results/cto-rl/campaign --heights 0:0.4:0.05 --episodes 20 --out reports/cto-rl/seed0/speed
# The grid, evaluate and report steps are the campaign bench/campaigns/cto-rl-campaign.yaml (`bench campaign
# run cto-rl-campaign`; `bench campaign show cto-rl-campaign --root .` prints the committed run's commands).
# The ablation beside it: bench/grids/cto-rl-ablation.yaml.
description: CTO-RL campaign, cto-rl vs ppo on LaikagoJumpUp-v0 and LaikagoHurdle-v0, 3 seeds x 1 M steps (issue 9)
envs: [LaikagoJumpUp-v0, LaikagoHurdle-v0]
algos: [cto-rl, ppo]
seeds: 0-2
timesteps: 1000000
preset: tuned
algo_overrides:  # the committed runs predate imitation v2, the default since issue 28 (a manifest without the key is v1)
  cto-rl: {imitation: v1}
eval: {freq: 100000}
test_episodes: 10
