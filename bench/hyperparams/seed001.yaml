# Old name of preset paper-tpe (paper 001): its hyperparameters are in paper-tpe.yaml beside this file.
# `--preset seed001` still works and gives exactly those values (bench.config.presets.ALIASES maps the
# name; this file is never read). It stays so that links to it in committed reports still resolve.
