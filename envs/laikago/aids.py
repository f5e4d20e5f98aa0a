"""Optional training aids of the Laikago envs (issue 28), all off by default.

Each aid is a constructor argument of :class:`~envs.laikago.env.LaikagoEnv` and a
documented deviation from paper 000, meant for the *training* envs only: bench passes
them through the ``train_env_kwargs`` hyperparameter, which only the training envs
receive (the evaluation envs of ``bench train`` and ``bench evaluate`` are built
without them, so every method is scored on paper 000's task).

* ``success_end_steps`` (int >= 0): the episode is *truncated* (not terminated: the
  value after it is bootstrapped, so ending is no penalty) that many control steps
  after the first success. Saves the flat running after success (at 0.1 m, 220 of
  341 evaluation steps came after it).
* ``success_bonus`` (float >= 0): added once to the reward of the step on which
  success is first reached (``info["reward_success"]``).
* ``x_curriculum`` ((x0, dx), x0 >= 0, dx >= 0): block distance curriculum. Block x ~
  U[x_low, min(x_high, x_max)], x_max starting at x0 and growing by dx after every
  successful episode of this env instance, up to the env's x range (10 m).
* ``height_levels`` (int >= 1) and ``height_start_level`` (1..levels, default 1):
  adaptive per-env height curriculum as legged_gym's terrain levels: at level k the
  block height ~ U[h_low, h_low + (h_high - h_low) k / levels]; an episode that ends
  in success moves this env instance one level up, one that ends without success one
  level down (bounded to 1..levels). Outcomes are counted when the next reset comes
  (so truncations by the TimeLimit wrapper count), only for episodes of >= 1 step.

A wrapper may set ``env.curriculum.counts = False`` after a reset: that episode's outcome then
moves neither curriculum (e.g. cto-rl's episodes started inside the reference, which say nothing
about the approach). Curriculum state lives in the env instance (one per vectorised env) and starts again
at a resumed run's new process; both curricula move within tens of episodes.
Reset options and fixed constructor values win over the curricula, as over the ranges.
Written by hand (a few lines of state; no library provides this for a Gymnasium env).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

AID_KWARGS = ("success_end_steps", "success_bonus", "x_curriculum", "height_levels", "height_start_level")


def _number(name: str, v: Any, low: float = 0.0) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v >= low and v < float("inf")):
        raise ValueError(f"training aid '{name}' must be a finite number >= {low:g}, got {v!r}")
    return float(v)


def _integer(name: str, v: Any, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise ValueError(f"training aid '{name}' must be an integer >= {low}, got {v!r}")
    return int(v)


@dataclass(frozen=True)
class Aids:
    """Validated aid settings (None / 0: off)."""

    success_end_steps: int | None = None
    success_bonus: float = 0.0
    x_curriculum: tuple[float, float] | None = None
    height_levels: int | None = None
    height_start_level: int = 1

    @classmethod
    def from_kwargs(cls, **kw: Any) -> "Aids":
        """Check every value (ValueError naming the aid and what is allowed)."""
        unknown = sorted(set(kw) - set(AID_KWARGS))
        if unknown:
            raise ValueError(f"unknown training aid {unknown[0]!r}; known: {', '.join(AID_KWARGS)}")
        end = kw.get("success_end_steps")
        xc = kw.get("x_curriculum")
        levels = kw.get("height_levels")
        start = kw.get("height_start_level", 1)
        if xc is not None:
            if not isinstance(xc, (list, tuple)) or len(xc) != 2:
                raise ValueError(f"training aid 'x_curriculum' must be [x0, dx] (metres), got {xc!r}")
            xc = (_number("x_curriculum x0", xc[0]), _number("x_curriculum dx", xc[1]))
        if levels is not None:
            levels = _integer("height_levels", levels, 1)
            start = _integer("height_start_level", start, 1)
            if start > levels:
                raise ValueError(f"training aid 'height_start_level' must be <= height_levels ({levels}), got {start}")
        return cls(
            success_end_steps=None if end is None else _integer("success_end_steps", end, 0),
            success_bonus=_number("success_bonus", kw.get("success_bonus", 0.0)),
            x_curriculum=xc, height_levels=levels, height_start_level=int(start),
        )

    @property
    def active(self) -> bool:
        return self != Aids()


def check_train_kwargs(kwargs: dict[str, Any]) -> None:
    """bench's check of ``train_env_kwargs`` for a Laikago env (ValueError when bad)."""
    Aids.from_kwargs(**kwargs)


class Curriculum:
    """Per-env curriculum state: the height level and the distance limit x_max."""

    def __init__(self, aids: Aids, height_range: tuple[float, float], x_range: tuple[float, float]):
        self.aids = aids
        self.base_height, self.base_x = height_range, x_range
        self.level = aids.height_start_level
        self.x_max = aids.x_curriculum[0] if aids.x_curriculum else x_range[1]
        self.counts = True  # False: the current episode will not move the curricula (set by a wrapper)

    def end_episode(self, success: bool) -> None:
        """Move the curricula after an episode of this env ended (success or not)."""
        a = self.aids
        if a.height_levels is not None:
            self.level = min(a.height_levels, self.level + 1) if success else max(1, self.level - 1)
        if a.x_curriculum is not None and success:
            self.x_max = min(self.base_x[1], self.x_max + a.x_curriculum[1])

    def height_range(self) -> tuple[float, float]:
        lo, hi = self.base_height
        if self.aids.height_levels is None:
            return lo, hi
        return lo, lo + (hi - lo) * self.level / self.aids.height_levels

    def x_range(self) -> tuple[float, float]:
        lo, hi = self.base_x
        return lo, max(lo, min(hi, self.x_max))
