"""Task-parameter sweeps of ``bench evaluate --sweep``: parsing and checking against the envs.

``height=0:0.4:0.05`` (start:stop:step, stop included) or ``height=0.1,0.2``; every value is
checked against the swept parameter's range in the env entries before any episode is run.
"""

from __future__ import annotations

import math

from bench.errors import UserError

MAX_SWEEP_VALUES = 1000


def _sweep_error(text: str, why: str = "") -> UserError:
    return UserError(f"sweep must look like height=0:0.4:0.05 (start:stop:step, stop included) or "
                     f"height=0.1,0.2{why}, got '{text}'", settings=["sweep"])


def parse_sweep(text: str | None) -> tuple[str, list[float]] | None:
    """``height=0:0.4:0.05`` -> ("height", [0, 0.05, ..., 0.4]); ``x=1,2,5`` -> ("x", [1, 2, 5]).

    Finite values only, at most :data:`MAX_SWEEP_VALUES` of them (counted before any is built).
    """
    if not text:
        return None
    name, sep, spec = text.partition("=")
    try:
        if not sep or not name.strip():
            raise ValueError
        if ":" in spec:
            lo, hi, step = (float(v) for v in spec.split(":"))
            if not all(math.isfinite(v) for v in (lo, hi, step)):
                raise _sweep_error(text, " with finite numbers")
            if step <= 0 or hi < lo:
                raise ValueError
            count = math.floor((hi - lo) / step + 1e-9) + 1
            if count > MAX_SWEEP_VALUES:
                raise UserError(f"sweep '{text}' has {count} values (more than {MAX_SWEEP_VALUES}); "
                                f"use a larger step", settings=["sweep"])
            values = [round(lo + k * step, 10) for k in range(count)]
        else:
            values = [float(v) for v in spec.split(",")]
            if not all(math.isfinite(v) for v in values):
                raise _sweep_error(text, " with finite numbers")
            if len(values) > MAX_SWEEP_VALUES:
                raise UserError(f"sweep '{text}' has {len(values)} values (more than {MAX_SWEEP_VALUES}); "
                                f"use fewer values", settings=["sweep"])
    except ValueError:
        raise _sweep_error(text) from None
    return name.strip(), values


def check_sweep(swept: tuple[str, list[float]], env_ids) -> dict[str, str]:
    """Check a sweep against the task parameters of the envs evaluated, before any episode.

    Returns ``{env_id: reason}`` for envs that have no such task parameter (their runs
    are skipped with that reason).  Raises :class:`UserError` when no env has it, or when
    a value lies outside the parameter's ``(low, high)`` range of an env that has it.
    """
    from bench.registry import get_env

    param, values = swept
    lacking: dict[str, str] = {}
    with_param = []
    for env_id in sorted(set(env_ids)):
        try:
            entry = get_env(env_id)
        except UserError:
            continue  # those runs are skipped for their env id anyway
        if param not in entry.task_params:
            names = ", ".join(entry.task_params) or "none"
            lacking[env_id] = f"{env_id} has no task parameter '{param}' (its task parameters: {names})"
            continue
        lo, hi = entry.task_params[param]
        bad = [v for v in values if not lo <= v <= hi]
        if bad:
            raise UserError(f"sweep {param}: {bad[0]:g} is outside {env_id}'s range [{lo:g}, {hi:g}]; "
                            f"use values within it", settings=["sweep"])
        with_param.append(env_id)
    if not with_param and lacking:
        raise UserError(f"sweep {param}: {next(iter(lacking.values()))}; choose one of its task parameters "
                        f"(see bench/registry.py ENVS)", settings=["sweep"])
    return lacking
