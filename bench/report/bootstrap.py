"""rliable's stratified bootstrap with a fixed seed: :func:`seeded` and the interval of one
statistic (used by :mod:`bench.report.stats` and :mod:`bench.report.curves`).

Reproducibility.  rliable 1.2's ``StratifiedBootstrap`` draws its resampling
indices from NumPy's *global* RNG (``np.random.choice``), so its
``random_state`` argument does not fix them.  Each interval estimate is
therefore computed inside :func:`seeded`, which seeds the global RNG with
``seed`` and restores the previous state afterwards, separately for every
algorithm (or pair, or curve): adding an algorithm to a report does not change
the intervals of the others, and ``np.random.seed(seed)`` followed by
``rliable.library.get_interval_estimates({algo: scores}, ...)`` reproduces any
one of them exactly.

Intervals are 95 % percentile intervals throughout.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

import numpy as np

CONFIDENCE = 0.95


@contextlib.contextmanager
def seeded(seed: int) -> Iterator[None]:
    """Seed NumPy's global RNG for the block (rliable's bootstrap uses it), then restore it."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def interval(scores, func, reps: int, seed: int):
    """Point estimate and (lower, upper) of ``func`` by rliable's stratified bootstrap.

    ``scores``: an array (runs x tasks x ...) for ``StratifiedBootstrap``, or a
    list of arrays for ``StratifiedIndependentBootstrap`` (probability of improvement).
    """
    import warnings

    from rliable import library as rly

    with seeded(seed), warnings.catch_warnings():
        # arch warns when a bootstrap statistic is constant (e.g. every run scores the same)
        warnings.simplefilter("ignore", RuntimeWarning)
        point, ci = rly.get_interval_estimates({"x": scores}, func, reps=reps,
                                               confidence_interval_size=CONFIDENCE)
    return np.asarray(point["x"], dtype=float), np.asarray(ci["x"], dtype=float)
