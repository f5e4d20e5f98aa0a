# Paper 002 reproduced (reports/seed002/README.md): VPG, TRPO and PPO on HalfCheetah-v5, Hopper-v5 and
# Walker2d-v5, 5 seeds x 300k with the paper's hyperparameters (preset paper-pg), then 3 seeds x 300k
# with public tuned settings (preset tuned). `bench campaign show paper-pg --root .` prints the
# commands of the committed run (results/seed002, results/seed002-tuned, reports/seed002/); without
# --root every path lies under runs/campaign/paper-pg/. The summaries are script steps:
# scripts/seed002/summarize.py (summary.md; it reads the committed Spinning Up table
# reports/seed002/spinningup.csv from the repository) and scripts/compare_presets.py (tuned/compare.md).
name: paper-pg
description: paper 002, VPG/TRPO/PPO on three MuJoCo tasks, preset paper-pg (5 seeds) and tuned (3 seeds), 300k steps
steps:
  - name: train
    kind: grid
    grid: paper-pg
    workers: 2
    out: results/seed002
    report_dir: reports/seed002/grid
  - name: report
    kind: report
    runs: results/seed002
    episodes_table: reports/seed002/grid/episodes.csv
    report_dir: reports/seed002/report
  - name: summarize
    kind: script
    script: scripts/seed002/summarize.py
    runs: results/seed002
    report: reports/seed002/report
    out: reports/seed002/summary.md
    paths: [report]
    outputs: [reports/seed002/summary.md]
  - name: train-tuned
    kind: grid
    grid: paper-pg
    preset: tuned
    seeds: 0-2
    workers: 2
    out: results/seed002-tuned
    report_dir: reports/seed002/tuned/grid
  - name: report-tuned
    kind: report
    runs: results/seed002-tuned
    episodes_table: reports/seed002/tuned/grid/episodes.csv
    report_dir: reports/seed002/tuned/report
  - name: compare
    kind: script
    script: scripts/compare_presets.py
    seed: '002'
    base: reports/seed002/report
    tuned: reports/seed002/tuned/report
    out: reports/seed002/tuned/compare.md
    paths: [base, tuned]
    outputs: [reports/seed002/tuned/compare.md]
