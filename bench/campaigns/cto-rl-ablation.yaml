# The CTO-RL ablation (issue 9) on LaikagoJumpUp-v0, seed 0: every variant of
# bench/grids/cto-rl-ablation.yaml in its own grid folder (500k steps; space.1M trains 1 M steps from
# step 0), then the test episodes of the 500k variants swept over block heights (40 per height and
# run). `bench campaign show cto-rl-ablation --root .` prints the commands of the committed run
# (results/cto-rl/ablation/<variant>, reports/cto-rl/ablation/); without --root every path lies under
# runs/campaign/cto-rl-ablation/. The committed run trained two variants side by side, in the order
# below. The evaluate step reads every run under results/cto-rl/ablation: run it before train-space
# (as here) to get the committed table's eight runs. Not steps: the 1 M extensions (each 500k folder
# copied to <variant>.1M, then the grid at --timesteps 1000000), and the scripts scripts/cto-rl/track.py,
# scripts/cto-rl/variants.py and python -m bench.ctorl.curves (bench/grids/cto-rl-ablation.yaml's header).
name: cto-rl-ablation
description: CTO-RL v0 ablation on LaikagoJumpUp-v0, seed 0, 8 variants x 500k steps + space.1M, swept test episodes
steps:
  - name: train
    kind: grid
    grid: cto-rl-ablation
    variants: [ppo, w0.50, rsi, wide, residual, w0.75, w0.25, w0.00]
    workers: 1
    out: results/cto-rl/ablation/{variant}
    report_dir: reports/cto-rl/ablation/{variant}
  - name: evaluate
    kind: evaluate
    runs: results/cto-rl/ablation
    sweep: height=0:0.4:0.05
    episodes: 40
    workers: 2
    report_dir: reports/cto-rl/ablation/evaluate
  - name: train-space
    kind: grid
    grid: cto-rl-ablation
    variant: space.1M
    workers: 1
    out: results/cto-rl/ablation/space.1M
    report_dir: reports/cto-rl/ablation/space.1M
  - name: evaluate-space
    kind: evaluate
    runs: results/cto-rl/ablation/space.1M
    sweep: height=0:0.4:0.05
    episodes: 40
    workers: 1
    report_dir: reports/cto-rl/ablation/space.1M/evaluate
