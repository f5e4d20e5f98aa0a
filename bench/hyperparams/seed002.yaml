# Old name of preset paper-pg (paper 002): its hyperparameters are in paper-pg.yaml beside this file.
# `--preset seed002` still works and gives exactly those values (bench.config.presets.ALIASES maps the
# name; this file is never read). It stays so that links to it in committed reports still resolve.
