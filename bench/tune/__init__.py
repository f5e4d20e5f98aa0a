"""Optuna studies driving :func:`bench.train.train` (``bench tune``).

space.py      search spaces as YAML data (studies/<algo>.yaml, --space overrides)
storage.py    journal file (default) or RDB URL; dead-worker handling
objective.py  the trial objective: seeds in lockstep, reporting, pruning, divergence
settings.py   TuneSettings and the trial errors
lockstep.py   the seeds' evaluations in lockstep, one prune verdict for all
seeds.py      where a trial's seeds train: one process per seed (SeedPool) or threads
study.py      create/load/check studies, the worker loop, --workers processes
report.py     trials table, best.yaml, figures, paper 001's Tables 1 and 2
final.py      retrain the best configuration and run its test episodes
"""
