# Paper 001 reproduced (reports/seed001/README.md): PPO, A2C, SAC and TD3 on BipedalWalker-v3, 3 seeds,
# on-policy 1M / off-policy 300k steps with the paper's Table 1 (preset paper-tpe), then the same grid with
# rl-baselines3-zoo's settings (preset tuned). `bench campaign show paper-tpe --root .` prints the
# commands of the committed run (results/seed001, results/seed001-tuned, reports/seed001/); without
# --root every path lies under runs/campaign/paper-tpe/. Not steps: the TPE studies (bench tune, their
# commands in reports/seed001/README.md), scripts/seed001/summarize.py and scripts/compare_presets.py.
name: paper-tpe
description: paper 001, PPO/A2C/SAC/TD3 on BipedalWalker-v3, preset paper-tpe (Table 1) and tuned, 3 seeds
steps:
  - name: train
    kind: grid
    grid: paper-tpe
    workers: 2
    out: results/seed001
    report_dir: reports/seed001/grid
  - name: report
    kind: report
    runs: results/seed001
    episodes_table: reports/seed001/grid/episodes.csv
    report_dir: reports/seed001/report
  - name: train-tuned
    kind: grid
    grid: paper-tpe
    preset: tuned
    workers: 2
    out: results/seed001-tuned
    report_dir: reports/seed001/tuned/grid
  - name: report-tuned
    kind: report
    runs: results/seed001-tuned
    episodes_table: reports/seed001/tuned/grid/episodes.csv
    report_dir: reports/seed001/tuned/report
