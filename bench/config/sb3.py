"""SB3 objects from resolved hyperparameters: constructor kwargs (policy_kwargs, activation classes
from a name table, never ``eval``, action noise) and the linear learning-rate schedule."""

from __future__ import annotations

from typing import Any

from bench.config.schema import ACTIVATIONS, SUITE_KEYS, algo_schema


# ------------------------------------------------------------------- building models
def model_kwargs(algo: str, hp: dict[str, Any], action_dim: int | None = None) -> dict[str, Any]:
    """Turn resolved hyperparameters into constructor kwargs for the algo class."""
    import torch.nn as nn

    from bench.registry import get_algo

    wrapper_keys = get_algo(algo).extra_schema()
    kwargs = {k: v for k, v in hp.items() if k not in SUITE_KEYS and k not in wrapper_keys}
    schema = algo_schema(algo)
    # keep only what differs from the class default, so SB3 sees plain arguments
    kwargs = {k: v for k, v in kwargs.items() if v != schema[k][1] or k in ("learning_rate",)}
    if "train_freq" in kwargs and isinstance(kwargs["train_freq"], list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    policy_kwargs: dict[str, Any] = {}
    if hp.get("net_arch") is not None:
        policy_kwargs["net_arch"] = hp["net_arch"]
    if hp.get("activation_fn") is not None:
        policy_kwargs["activation_fn"] = getattr(nn, ACTIVATIONS[hp["activation_fn"]])
    if hp.get("log_std_init") is not None:
        policy_kwargs["log_std_init"] = hp["log_std_init"]
    if hp.get("ortho_init") is not None:
        policy_kwargs["ortho_init"] = hp["ortho_init"]
    policy_kwargs.update(hp.get("policy_kwargs_extra") or {})
    if policy_kwargs:
        kwargs["policy_kwargs"] = policy_kwargs
    if hp.get("learning_rate_schedule") == "linear":
        lr0 = float(hp["learning_rate"])
        kwargs["learning_rate"] = LinearSchedule(lr0)
    if hp.get("clip_range_schedule") == "linear":  # SB3's own class: no suite import to unpickle it
        from stable_baselines3.common.utils import LinearSchedule as SB3Linear

        kwargs["clip_range"] = SB3Linear(float(hp["clip_range"]), 0.0, 1.0)
    if hp.get("noise_type", "none") not in ("none", None) and action_dim:
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        cls = NormalActionNoise if hp["noise_type"] == "normal" else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = cls(mean=np.zeros(action_dim), sigma=hp["noise_std"] * np.ones(action_dim))
    return kwargs


class LinearSchedule:
    """``lr(progress_remaining) = lr0 * progress_remaining`` (picklable, unlike a lambda)."""

    def __init__(self, initial: float):
        self.initial = initial

    def __call__(self, progress_remaining: float) -> float:
        return self.initial * progress_remaining

    def __repr__(self) -> str:
        return f"LinearSchedule({self.initial})"


# SB3 pickles the schedule into model.zip by its class's module: the name it has always had, so
# committed models load and new ones are written byte for byte as before the config split.
LinearSchedule.__module__ = "bench.config"
