"""The two registries: environments and algorithms.

Adding an environment or an algorithm is one new entry here (plus, for an
algorithm, its default hyperparameters in ``bench/hyperparams/*.yaml``).
Nothing else in the suite switches on names: every consumer goes through
:func:`get_env` / :func:`get_algo` and reads the entry's metadata.

Entries hold import paths as strings, so importing this module imports no
simulator and no deep-learning library.
"""

from __future__ import annotations

import difflib
import importlib
from dataclasses import dataclass, field
from typing import Any, Literal

from bench.errors import UserError


@dataclass(frozen=True)
class EnvEntry:
    """An environment the suite knows about.

    Attributes:
        id: Gymnasium id passed to ``gymnasium.make``.
        family: simulator family (``box2d``, ``mujoco``, ``laikago``, ``gymnasium``).
        eval_freq: default steps between periodic evaluations in ``bench train``.
        eval_episodes: default episodes per periodic evaluation.
        register_module: module to import before ``gymnasium.make`` (our own envs).
        task_params: episode parameters settable through ``reset(options=...)`` and
            reported in ``info`` (what ``bench evaluate --sweep`` can sweep).
        description: one line for ``bench list``.
    """

    id: str
    family: str
    eval_freq: int = 10_000
    eval_episodes: int = 5
    register_module: str | None = None
    task_params: tuple[str, ...] = ()
    description: str = ""
    make_kwargs: dict[str, Any] = field(default_factory=dict)

    def make(self, render_mode: str | None = None, **kwargs: Any):
        """Create the (unwrapped by us) Gymnasium environment."""
        import gymnasium as gym

        if self.register_module:
            importlib.import_module(self.register_module)
        return gym.make(self.id, render_mode=render_mode, **{**self.make_kwargs, **kwargs})


@dataclass(frozen=True)
class AlgoEntry:
    """An algorithm: an SB3-compatible class and what kind of learner it is."""

    name: str
    class_path: str  # "module:ClassName"
    kind: Literal["on_policy", "off_policy"]
    description: str = ""

    def load_class(self):
        module, _, attr = self.class_path.partition(":")
        return getattr(importlib.import_module(module), attr)


ENVS: dict[str, EnvEntry] = {
    e.id: e
    for e in [
        EnvEntry("BipedalWalker-v3", "box2d", eval_freq=20_000, eval_episodes=5,
                 description="Box2D 2-D biped, 24-dim obs, 4 torques (seed 001)"),
        EnvEntry("HalfCheetah-v5", "mujoco", eval_freq=10_000, eval_episodes=5,
                 description="MuJoCo planar cheetah, 17-dim obs, 6 torques (seed 002)"),
        EnvEntry("Hopper-v5", "mujoco", eval_freq=10_000, eval_episodes=5,
                 description="MuJoCo one-legged hopper, 11-dim obs, 3 torques (seed 002)"),
        EnvEntry("Walker2d-v5", "mujoco", eval_freq=10_000, eval_episodes=5,
                 description="MuJoCo planar biped, 17-dim obs, 6 torques (seed 002)"),
        EnvEntry("LaikagoJumpUp-v0", "laikago", eval_freq=20_000, eval_episodes=10,
                 register_module="envs", task_params=("height", "x"),
                 description="Laikago quadruped jumps onto a 0-0.4 m block (seed 000)"),
        EnvEntry("LaikagoHurdle-v0", "laikago", eval_freq=20_000, eval_episodes=10,
                 register_module="envs", task_params=("height", "x"),
                 description="Laikago quadruped clears a 0-0.4 m, 0.6 m wide hurdle (seed 000)"),
    ]
}

ALGOS: dict[str, AlgoEntry] = {
    a.name: a
    for a in [
        AlgoEntry("vpg", "bench.algos.vpg:VPG", "on_policy",
                  "vanilla policy gradient / REINFORCE with GAE baseline (Spinning Up)"),
        AlgoEntry("trpo", "sb3_contrib:TRPO", "on_policy", "trust region policy optimisation (sb3-contrib)"),
        AlgoEntry("ppo", "stable_baselines3:PPO", "on_policy", "proximal policy optimisation (SB3)"),
        AlgoEntry("a2c", "stable_baselines3:A2C", "on_policy", "advantage actor-critic (SB3)"),
        AlgoEntry("sac", "stable_baselines3:SAC", "off_policy", "soft actor-critic (SB3)"),
        AlgoEntry("td3", "stable_baselines3:TD3", "off_policy", "twin delayed DDPG (SB3)"),
    ]
}


def _unknown(kind: str, name: str, known: list[str], hint: str) -> UserError:
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.4)
    if not close:  # case-insensitive / substring fallbacks for ids like "hopper"
        low = name.lower()
        close = [k for k in known if low in k.lower()][:3]
    suggestion = f"did you mean {', '.join(close)}? " if close else ""
    return UserError(f"unknown {kind} '{name}': {suggestion}{hint}")


def get_algo(name: str) -> AlgoEntry:
    """Look up an algorithm by name (case-insensitive)."""
    entry = ALGOS.get(name.lower())
    if entry is None:
        raise _unknown("algorithm", name, list(ALGOS),
                       f"choose one of {', '.join(ALGOS)} (see `bench list`)")
    return entry


def get_env(name: str) -> EnvEntry:
    """Look up an environment: a registry entry, or any registered Gymnasium id."""
    if name in ENVS:
        return ENVS[name]
    import gymnasium as gym

    if name in gym.registry:
        return EnvEntry(name, "gymnasium", description="Gymnasium id (not a suite entry)")
    known = list(ENVS) + [k for k in gym.registry if k not in ENVS]
    raise _unknown("environment", name, known,
                   "use a suite id from `bench list` or any registered Gymnasium id")
