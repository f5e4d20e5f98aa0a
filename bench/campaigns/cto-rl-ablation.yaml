# The CTO-RL ablation (issue 9) on LaikagoJumpUp-v0, seed 0, end to end: every variant of
# bench/grids/cto-rl-ablation.yaml in its own grid folder (500k steps; space.1M trains 1 M steps from
# step 0), the test episodes of the 500k variants swept over block heights (40 per height and run), the
# tracking table (scripts/cto-rl/track.py), the training-success curves (python -m bench.ctorl.curves)
# and the per-variant success table (scripts/cto-rl/variants.py); then the 1 M extensions of the six
# non-default variants (each 500k grid folder copied with its checkpoints to <variant>.1M, then the
# grid at 1 M steps continues the copy) with the same analysis. `bench campaign show cto-rl-ablation
# --root .` prints the commands of the committed run (results/cto-rl/ablation/<variant>,
# reports/cto-rl/ablation/); without --root every path lies under runs/campaign/cto-rl-ablation/. The
# committed run trained two variants side by side, in the order below. The evaluate step reads every run
# under results/cto-rl/ablation: run it before train-space (as here) to get the committed table's eight
# runs. Inputs from outside this campaign: the track step reads all of results/cto-rl (the cto-rl
# campaign's runs too: run bench/campaigns/cto-rl-campaign.yaml with the same --root first), and the
# variants steps the committed seed-0 sweep reports/cto-rl/seed0/evaluate/episodes.csv (read from the
# repository, `from_repository`).
name: cto-rl-ablation
description: CTO-RL v0 ablation on LaikagoJumpUp-v0, seed 0, 8 variants x 500k steps + space.1M + six 1 M extensions, swept test episodes, tracking, curves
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
  - name: track
    kind: script
    script: scripts/cto-rl/track.py
    runs: results/cto-rl
    heights: 0,0.1,0.2,0.3
    episodes: 10
    out: reports/cto-rl/ablation/track
    outputs: [reports/cto-rl/ablation/track/track.csv]
  - name: curves
    kind: module
    module: bench.ctorl.curves
    variants: [ppo, w0.50, rsi, wide, residual, w0.75, w0.25, w0.00]
    runs: results/cto-rl/ablation/{variant}
    out: reports/cto-rl/ablation/curves/{variant}
    outputs:
      - reports/cto-rl/ablation/curves/{variant}/success_vs_steps.csv
  - name: variants
    kind: script
    script: scripts/cto-rl/variants.py
    episodes: [reports/cto-rl/seed0/evaluate/episodes.csv, reports/cto-rl/ablation/evaluate/episodes.csv]
    out: reports/cto-rl/ablation/variants
    paths: [episodes]
    from_repository: [reports/cto-rl/seed0/evaluate/episodes.csv]
    outputs: [reports/cto-rl/ablation/variants/variants.csv]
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
  - name: track-space
    kind: script
    script: scripts/cto-rl/track.py
    runs: results/cto-rl/ablation/space.1M
    heights: 0,0.1,0.2,0.3
    episodes: 10
    out: reports/cto-rl/ablation/track_space.1M
    outputs: [reports/cto-rl/ablation/track_space.1M/track.csv]
  - name: copy-1M
    kind: copy
    variants: [rsi, wide, residual, w0.75, w0.25, w0.00]
    source: results/cto-rl/ablation/{variant}
    out: results/cto-rl/ablation/{variant}.1M
  - name: train-1M
    kind: grid
    grid: cto-rl-ablation
    variants: [rsi, wide, residual, w0.75, w0.25, w0.00]
    timesteps: 1000000
    workers: 1
    out: results/cto-rl/ablation/{variant}.1M
    report_dir: reports/cto-rl/ablation/{variant}.1M
  - name: evaluate-1M
    kind: evaluate
    variants: [rsi, wide, residual, w0.75, w0.25, w0.00]
    runs: results/cto-rl/ablation/{variant}.1M
    sweep: height=0:0.4:0.05
    episodes: 40
    workers: 1
    report_dir: reports/cto-rl/ablation/evaluate_1M/{variant}
  - name: track-1M
    kind: script
    script: scripts/cto-rl/track.py
    variants: [rsi, wide, residual, w0.75, w0.25, w0.00]
    runs: results/cto-rl/ablation/{variant}.1M
    heights: 0,0.1,0.2,0.3
    episodes: 10
    out: reports/cto-rl/ablation/track_1M/{variant}
    outputs:
      - reports/cto-rl/ablation/track_1M/{variant}/track.csv
  - name: curves-1M
    kind: module
    module: bench.ctorl.curves
    variants: [rsi, wide, residual, w0.75, w0.25, w0.00]
    runs: results/cto-rl/ablation/{variant}.1M
    out: reports/cto-rl/ablation/curves/{variant}.1M
    outputs:
      - reports/cto-rl/ablation/curves/{variant}.1M/success_vs_steps.csv
  - name: variants-1M
    kind: script
    script: scripts/cto-rl/variants.py
    episodes: [reports/cto-rl/seed0/evaluate/episodes.csv, reports/cto-rl/ablation/evaluate_1M/rsi/episodes.csv,
               reports/cto-rl/ablation/evaluate_1M/wide/episodes.csv, reports/cto-rl/ablation/evaluate_1M/residual/episodes.csv,
               reports/cto-rl/ablation/evaluate_1M/w0.75/episodes.csv, reports/cto-rl/ablation/evaluate_1M/w0.25/episodes.csv,
               reports/cto-rl/ablation/evaluate_1M/w0.00/episodes.csv]
    out: reports/cto-rl/ablation/variants_1M
    paths: [episodes]
    from_repository: [reports/cto-rl/seed0/evaluate/episodes.csv]
    outputs: [reports/cto-rl/ablation/variants_1M/variants.csv]
