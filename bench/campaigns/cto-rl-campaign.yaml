# The CTO-RL campaign (issue 9): cto-rl vs ppo on both v0 Laikago tasks, 3 seeds x 1 M steps
# (bench/grids/cto-rl-campaign.yaml), then 40 test episodes per block height, run and seed, and the
# rliable report. `bench campaign show cto-rl-campaign --root .` prints the commands of the committed
# run (results/cto-rl/campaign, reports/cto-rl/campaign, reports/cto-rl/seeds012/); without --root every
# path lies under runs/campaign/cto-rl-campaign/. The committed run trained seed by seed (the grid
# header's --seeds 0, then 1, then all), which the one grid step does in grid order instead. The
# training-success curves and the speed to success are module steps (python -m bench.ctorl.curves,
# python -m bench.ctorl.speed); the committed speed table (reports/cto-rl/seed0/speed) was measured when
# only the seed-0 cells were trained, so a rerun after the one grid step measures seeds 0-2.
name: cto-rl-campaign
description: CTO-RL campaign, cto-rl vs ppo on LaikagoJumpUp-v0 and LaikagoHurdle-v0, 3 seeds x 1 M steps, swept test episodes, report
steps:
  - name: train
    kind: grid
    grid: cto-rl-campaign
    workers: 2
    out: results/cto-rl/campaign
    report_dir: reports/cto-rl/campaign
  - name: evaluate
    kind: evaluate
    runs: results/cto-rl/campaign
    sweep: height=0:0.4:0.05
    episodes: 40
    workers: 2
    report_dir: reports/cto-rl/seeds012/evaluate
  - name: report
    kind: report
    runs: results/cto-rl/campaign
    episodes_table: reports/cto-rl/seeds012/evaluate/episodes.csv
    report_dir: reports/cto-rl/seeds012/report
  - name: curves
    kind: module
    module: bench.ctorl.curves
    runs: results/cto-rl/campaign
    out: reports/cto-rl/seeds012/curves
    outputs: [reports/cto-rl/seeds012/curves/success_vs_steps.csv]
  - name: speed
    kind: module
    module: bench.ctorl.speed
    runs: results/cto-rl/campaign
    heights: 0:0.4:0.05
    episodes: 20
    out: reports/cto-rl/seed0/speed
    outputs: [reports/cto-rl/seed0/speed/speed.csv]
