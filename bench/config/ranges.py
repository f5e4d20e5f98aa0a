"""Valid ranges of numeric hyperparameters (:data:`RANGES`, checked by :func:`check_range`) and the
upper bounds of the command line's budgets and counts (:data:`BUDGET_LIMITS`, :func:`check_budget`):
ranges as data, read by validation and by ``bench.cli``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from bench.errors import UserError


@dataclass(frozen=True)
class Range:
    """A valid numeric range ``low .. high``; ``*_open`` excludes the end point."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = True

    def __contains__(self, v: float) -> bool:
        lo_ok = v > self.low if self.low_open else v >= self.low
        hi_ok = v < self.high if self.high_open else v <= self.high
        return bool(lo_ok and hi_ok)

    def __str__(self) -> str:
        return f"{'(' if self.low_open else '['}{_num(self.low)}, {_num(self.high)}{')' if self.high_open else ']'}"


def _num(v: float) -> str:
    return "inf" if v == math.inf else "-inf" if v == -math.inf else f"{v:g}"


_POSITIVE = Range(0.0, low_open=True)
_AT_LEAST_0 = Range(0.0)
_AT_LEAST_1 = Range(1)
_UNIT = Range(0.0, 1.0, high_open=False)
_UNIT_OPEN_LOW = Range(0.0, 1.0, low_open=True, high_open=False)

# Valid ranges of numeric hyperparameters (any algorithm that has the key).  A value
# of another type (SAC's ent_coef "auto", train_freq [1, "episode"], null) is left
# to the type check; every float must also be finite.
RANGES: dict[str, Range] = {
    "n_envs": _AT_LEAST_1, "n_steps": _AT_LEAST_1, "batch_size": _AT_LEAST_1, "n_epochs": _AT_LEAST_1,
    "buffer_size": _AT_LEAST_1, "learning_starts": Range(0), "train_freq": _AT_LEAST_1,
    "gradient_steps": Range(-1), "policy_delay": _AT_LEAST_1, "target_update_interval": _AT_LEAST_1,
    "vf_iters": _AT_LEAST_1, "cg_max_steps": _AT_LEAST_1, "n_critic_updates": _AT_LEAST_1,
    "line_search_max_iter": _AT_LEAST_1, "stats_window_size": _AT_LEAST_1,
    "learning_rate": _POSITIVE, "vf_learning_rate": _POSITIVE, "clip_range": _POSITIVE,
    "clip_range_vf": _POSITIVE, "max_grad_norm": _POSITIVE, "target_kl": _POSITIVE,
    "rms_prop_eps": _POSITIVE, "cg_damping": _AT_LEAST_0,
    "gamma": _UNIT, "gae_lambda": _UNIT, "tau": _UNIT_OPEN_LOW,
    "line_search_shrinking_factor": Range(0.0, 1.0, low_open=True, high_open=True),
    "ent_coef": _AT_LEAST_0, "vf_coef": _AT_LEAST_0, "noise_std": _AT_LEAST_0,
    "target_policy_noise": _AT_LEAST_0, "target_noise_clip": _AT_LEAST_0, "sde_sample_freq": Range(-1),
    "top_quantiles_to_drop_per_net": Range(0),
}


#: Upper bounds of the command line's budgets and counts, by option (argparse dest) name: past
#: them no machine finishes (10**12 steps are about three years at 10 000 steps/s), so such a
#: value is a typo. bench.cli checks every parsed option of these names before a command runs.
MAX_STEPS = 10**12
MAX_EPISODES = 10**7
BUDGET_LIMITS: dict[str, int] = {
    "timesteps": MAX_STEPS, "final_timesteps": MAX_STEPS, "scaling_steps": MAX_STEPS,
    "eval_freq": MAX_STEPS, "checkpoint_freq": MAX_STEPS,
    "episodes": MAX_EPISODES, "eval_episodes": MAX_EPISODES, "test_episodes": MAX_EPISODES,
    "trials": 10**6, "repeats": 10**4, "iterations": 10**7, "reps": 10**8, "fast_reps": 10**8,
}


def check_budget(name: str, value: Any) -> None:
    """UserError when an integer setting ``name`` exceeds :data:`BUDGET_LIMITS`."""
    limit = BUDGET_LIMITS.get(name)
    if limit is not None and isinstance(value, int) and not isinstance(value, bool) and value > limit:
        raise UserError(f"{name} {value} is past any machine's budget (at most {limit:,}); "
                        f"pass a smaller {name}", settings=[name])


def check_range(key: str, value: Any, where: str) -> None:
    """Raise UserError when a numeric ``value`` of ``key`` is not finite or outside :data:`RANGES`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    if isinstance(value, float) and not math.isfinite(value):
        raise UserError(f"hyperparameter '{key}' ({where}) = {value} is not a finite number; "
                        f"use a value in {RANGES.get(key, Range())}")
    if key in RANGES and value not in RANGES[key]:
        raise UserError(f"hyperparameter '{key}' ({where}) = {value} is out of range; "
                        f"use a value in {RANGES[key]}")
