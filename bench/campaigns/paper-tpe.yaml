# Paper 001 reproduced (reports/seed001/README.md): PPO, A2C, SAC and TD3 on BipedalWalker-v3, 3 seeds,
# on-policy 1M / off-policy 300k steps with the paper's Table 1 (preset paper-tpe), then the same grid with
# rl-baselines3-zoo's settings (preset tuned), the TPE studies of scripts/seed001/tune.sh (one per
# algorithm over paper 001's tuned hyperparameters, 2 seeds per trial, 20 trials, reduced per-trial
# budgets, the best retrained on seeds 2-4 at the full budget; the old names seed001 / seed001_<algo>
# as tune.sh passes them, so the studies' reports print them as committed), their Tables 1 and 2, and
# the summaries (scripts/seed001/summarize.py, scripts/compare_presets.py). `bench campaign show
# paper-tpe --root .` prints the commands of the committed run (results/seed001, results/seed001-tuned,
# results/seed001-tune, reports/seed001/); without --root every path lies under runs/campaign/paper-tpe/.
name: paper-tpe
description: paper 001, PPO/A2C/SAC/TD3 on BipedalWalker-v3, preset paper-tpe (Table 1) and tuned, 3 seeds, TPE studies, summaries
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
  - name: tune-onpolicy
    kind: tune
    variants: [ppo, a2c]
    algo: '{variant}'
    env: BipedalWalker-v3
    space: seed001_{variant}
    preset: seed001
    seeds_per_trial: 2
    trials: 20
    workers: 2
    timesteps: 100000
    eval_freq: 20000
    final_timesteps: 1000000
    final_test: true
    final_seeds: 3
    storage: results/seed001-tune/studies.journal
    out: results/seed001-tune
    report_dir: reports/seed001/tune
  - name: tune-offpolicy
    kind: tune
    variants: [sac, td3]
    algo: '{variant}'
    env: BipedalWalker-v3
    space: seed001_{variant}
    preset: seed001
    seeds_per_trial: 2
    trials: 20
    workers: 2
    timesteps: 30000
    eval_freq: 6000
    final_timesteps: 300000
    final_test: true
    final_seeds: 3
    storage: results/seed001-tune/studies.journal
    out: results/seed001-tune
    report_dir: reports/seed001/tune
  - name: tune-tables
    kind: tune
    tables: true
    env: BipedalWalker-v3
    storage: results/seed001-tune/studies.journal
    out: reports/seed001/tune/tables
  - name: summarize
    kind: script
    script: scripts/seed001/summarize.py
    runs: results/seed001
    grid: reports/seed001/grid
    report: reports/seed001/report
    tune: reports/seed001/tune
    tune_runs: results/seed001-tune
    out: reports/seed001/summary.md
    paths: [grid, report, tune, tune_runs]
    outputs: [reports/seed001/summary.md]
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
  - name: summarize-tuned
    kind: script
    script: scripts/seed001/summarize.py
    runs: results/seed001-tuned
    grid: reports/seed001/tuned/grid
    report: reports/seed001/tuned/report
    tune: reports/seed001/tuned
    tune_runs: results/seed001-tune
    out: reports/seed001/tuned/summary.md
    paths: [grid, report, tune, tune_runs]
    outputs: [reports/seed001/tuned/summary.md]
  - name: compare
    kind: script
    script: scripts/compare_presets.py
    seed: '001'
    base: reports/seed001/report
    tuned: reports/seed001/tuned/report
    out: reports/seed001/tuned/compare.md
    paths: [base, tuned]
    outputs: [reports/seed001/tuned/compare.md]
