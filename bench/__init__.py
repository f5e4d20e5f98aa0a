"""locomotion-bench: an RL benchmark suite for legged locomotion.

Data flows one way: registry + config -> train (run folder) -> evaluate (tidy
table) -> report (figures, tables).  Tuning drives train; CTO writes a buffer
that CTO-RL's train reads.
"""

__version__ = "0.1.0"


def load_run(path, render_mode=None):
    """A finished run's ``(model, env)``: the plain-class model and its evaluation env with the run's
    wrapper and VecNormalize statistics (``training=False``); see :mod:`bench.load`."""
    from bench.load import load_run as _load_run

    return _load_run(path, render_mode=render_mode)
