"""How the report writes a number in a table cell (:func:`fmt`) and an estimate with its interval
(:func:`ci`): used by the layout (:mod:`bench.report.layout`) and the Markdown / HTML tables
(:mod:`bench.report.render`)."""

from __future__ import annotations

import numpy as np


def fmt(v) -> str:
    """A table cell: "" for None / NaN / NA, integers as such, floats with 0, 1 or 3 decimals by size."""
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        a = abs(float(v))
        if a >= 1000:
            return f"{v:.0f}"
        if a >= 100:
            return f"{v:.1f}"
        return f"{v:.3f}"
    import pandas as pd

    if v is pd.NA:
        return ""
    return str(v)


def ci(est, lo, hi) -> str:
    """An estimate with its interval, ``"est [lo, hi]"``, each number as :func:`fmt` writes it."""
    return f"{fmt(est)} [{fmt(lo)}, {fmt(hi)}]"
