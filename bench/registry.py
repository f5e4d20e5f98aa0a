"""The two registries: environments and algorithms.

Adding an environment or an algorithm is one new entry here (an algorithm's tuned
defaults, if it has any, go in ``bench/hyperparams/tuned.yaml``; the ``sb3`` preset covers
every algorithm by itself).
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
            reported in ``info`` (what ``bench evaluate --sweep`` can sweep), each with
            its valid closed range ``(low, high)``.
        info_keywords: ``info`` keys the training Monitor records per episode.
        distance_key: ``info`` key holding the forward position (for forward distance
            beside return in tables), or None when the env exposes none.
        description: one line for ``bench list``.
        make_kwargs: constructor kwargs of every env made from this entry.
        train_kwargs_check: ``"module:function"`` called with the ``train_env_kwargs``
            hyperparameter (constructor kwargs the *training* envs alone get, e.g.
            training aids); raises ValueError for a bad one. None: the env takes none.
    """

    id: str
    family: str
    eval_freq: int = 10_000
    eval_episodes: int = 5
    register_module: str | None = None
    task_params: dict[str, tuple[float, float]] = field(default_factory=dict)
    info_keywords: tuple[str, ...] = ()
    distance_key: str | None = None
    description: str = ""
    make_kwargs: dict[str, Any] = field(default_factory=dict)
    train_kwargs_check: str | None = None

    def check_train_kwargs(self, kwargs: dict[str, Any]) -> None:
        """Raise :class:`UserError` unless ``kwargs`` are valid training-only env kwargs."""
        if not self.train_kwargs_check:
            raise UserError(f"hyperparameter 'train_env_kwargs' is not supported by {self.id} (it takes no "
                            f"training-only env kwargs); remove it")
        try:
            _load(self.train_kwargs_check)(dict(kwargs))
        except ValueError as exc:
            raise UserError(f"hyperparameter 'train_env_kwargs' for {self.id}: {exc}") from None

    def make(self, render_mode: str | None = None, **kwargs: Any):
        """Create the (unwrapped by us) Gymnasium environment."""
        import gymnasium as gym

        if self.register_module:
            importlib.import_module(self.register_module)
        return gym.make(self.id, render_mode=render_mode, **{**self.make_kwargs, **kwargs})


def _load(path: str):
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


@dataclass(frozen=True)
class AlgoEntry:
    """An algorithm: an SB3-compatible class and everything the rest of the suite reads.

    Attributes:
        name: registry name (``--algo``).
        class_path: ``"module:ClassName"`` of the SB3-compatible class; a saved model
            loads with ``ClassName.load``.
        kind: ``on_policy`` or ``off_policy`` (replay buffers, suite keys).
        description: one line for ``bench list``.
        search_space: stem of the Optuna search space ``studies/<stem>.yaml``
            (default: the name).
        smoke: hyperparameter overrides for smoke budgets (contract tests, the smoke
            grid): tiny rollouts, early learning starts.
        env_wrapper: ``"module:function"`` called as ``function(env, hp, env_entry,
            training=bool)`` around every training and evaluation env (before
            Monitor); None for none.
        extra_keys: ``"module:ATTR"`` naming a mapping ``key -> (types, default, help)``
            of hyperparameters the wrapper consumes (validated like the others, never
            passed to the class constructor).
        families: env families it runs on (None: any).
        policy: the default of the ``policy`` hyperparameter: the SB3 policy name the class
            knows (``MlpPolicy``; recurrent PPO: ``MlpLstmPolicy``).
        backends: ``backend -> "module:ClassName"`` of the same algorithm in another
            implementation of SB3's API (``sbx``: SBX, SB3 in JAX), for ``--backend``; the
            ``sb3`` backend is ``class_path`` itself (see :mod:`bench.backend`).
        validator: ``"module:function"`` called as ``function(hp, env_entry)`` when the
            hyperparameters are resolved (before anything is written); raises
            :class:`UserError` for values the types alone do not rule out. None for none.
    """

    name: str
    class_path: str
    kind: Literal["on_policy", "off_policy"]
    description: str = ""
    search_space: str | None = None
    smoke: dict[str, Any] = field(default_factory=dict)
    env_wrapper: str | None = None
    extra_keys: str | None = None
    families: tuple[str, ...] | None = None
    validator: str | None = None
    policy: str = "MlpPolicy"
    backends: dict[str, str] = field(default_factory=dict)

    def load_class(self):
        return _load(self.class_path)

    @property
    def space_name(self) -> str:
        return self.search_space or self.name

    def extra_schema(self) -> dict[str, tuple[tuple, Any, str]]:
        """The wrapper's own hyperparameters (empty without a wrapper)."""
        return dict(_load(self.extra_keys)) if self.extra_keys else {}

    def check_env(self, env: "EnvEntry") -> None:
        """Raise :class:`UserError` when this algorithm cannot run on ``env``."""
        if self.families is not None and env.family not in self.families:
            runs_on = [e for e, entry in ENVS.items() if entry.family in self.families]
            raise UserError(f"algorithm '{self.name}' runs only on {', '.join(runs_on)}, "
                            f"not on '{env.id}'; pick one of those envs")

    def validate(self, hp: dict[str, Any], env_entry: "EnvEntry") -> None:
        """Run the algorithm's validator on resolved hyperparameters (no-op without one)."""
        if self.validator:
            _load(self.validator)(hp, env_entry)

    def wrap_env(self, env, hp: dict[str, Any], env_entry: "EnvEntry", training: bool):
        """Apply the algorithm's env wrapper (identity without one)."""
        if not self.env_wrapper:
            return env
        return _load(self.env_wrapper)(env, hp, env_entry, training=training)


# Block height and distance ranges of the Laikago tasks (paper 000), as the envs check them.
from envs import TASK_PARAM_RANGES as LAIKAGO_TASK_PARAMS  # noqa: E402  (imports no simulator)

ENVS: dict[str, EnvEntry] = {
    e.id: e
    for e in [
        EnvEntry("BipedalWalker-v3", "box2d", eval_freq=20_000, eval_episodes=5,
                 description="Box2D 2-D biped, 24-dim obs, 4 torques (paper 001)"),
        EnvEntry("HalfCheetah-v5", "mujoco", eval_freq=10_000, eval_episodes=5, distance_key="x_position",
                 description="MuJoCo planar cheetah, 17-dim obs, 6 torques (paper 002)"),
        EnvEntry("Hopper-v5", "mujoco", eval_freq=10_000, eval_episodes=5, distance_key="x_position",
                 description="MuJoCo one-legged hopper, 11-dim obs, 3 torques (paper 002)"),
        EnvEntry("Walker2d-v5", "mujoco", eval_freq=10_000, eval_episodes=5, distance_key="x_position",
                 description="MuJoCo planar biped, 17-dim obs, 6 torques (paper 002)"),
        EnvEntry("LaikagoJumpUp-v0", "laikago", eval_freq=20_000, eval_episodes=10,
                 register_module="envs", task_params=LAIKAGO_TASK_PARAMS,
                 info_keywords=("is_success",), distance_key="x_position",
                 description="Laikago quadruped jumps onto a 0-0.4 m block (paper 000)"),
        EnvEntry("LaikagoHurdle-v0", "laikago", eval_freq=20_000, eval_episodes=10,
                 register_module="envs", task_params=LAIKAGO_TASK_PARAMS,
                 info_keywords=("is_success",), distance_key="x_position",
                 description="Laikago quadruped clears a 0-0.4 m, 0.6 m wide hurdle (paper 000)"),
        # v1: physics at 5 ms x 6 (same 30 ms control step), ~2x faster; optional training aids
        EnvEntry("LaikagoJumpUp-v1", "laikago", eval_freq=20_000, eval_episodes=10,
                 register_module="envs", task_params=LAIKAGO_TASK_PARAMS,
                 info_keywords=("is_success",), distance_key="x_position",
                 train_kwargs_check="envs.laikago.aids:check_train_kwargs",
                 description="LaikagoJumpUp-v0 with 5 ms physics and optional training aids (issue 28)"),
        EnvEntry("LaikagoHurdle-v1", "laikago", eval_freq=20_000, eval_episodes=10,
                 register_module="envs", task_params=LAIKAGO_TASK_PARAMS,
                 info_keywords=("is_success",), distance_key="x_position",
                 train_kwargs_check="envs.laikago.aids:check_train_kwargs",
                 description="LaikagoHurdle-v0 with 5 ms physics and optional training aids (issue 28)"),
    ]
}

ALGOS: dict[str, AlgoEntry] = {
    a.name: a
    for a in [
        AlgoEntry("vpg", "bench.algos.vpg:VPG", "on_policy",
                  "vanilla policy gradient / REINFORCE with GAE baseline (Spinning Up)",
                  smoke={"n_steps": 64, "vf_iters": 2}),
        AlgoEntry("trpo", "sb3_contrib:TRPO", "on_policy", "trust region policy optimisation (sb3-contrib)",
                  smoke={"n_steps": 64, "batch_size": 64}),
        AlgoEntry("ppo", "stable_baselines3:PPO", "on_policy", "proximal policy optimisation (SB3)",
                  smoke={"n_steps": 64, "batch_size": 64, "n_epochs": 1}),
        AlgoEntry("a2c", "stable_baselines3:A2C", "on_policy", "advantage actor-critic (SB3)",
                  smoke={"n_steps": 8}),
        AlgoEntry("sac", "stable_baselines3:SAC", "off_policy", "soft actor-critic (SB3)",
                  smoke={"learning_starts": 100, "batch_size": 32, "buffer_size": 1000},
                  backends={"sbx": "sbx:SAC"}),
        AlgoEntry("td3", "stable_baselines3:TD3", "off_policy", "twin delayed DDPG (SB3)",
                  smoke={"learning_starts": 100, "batch_size": 32, "buffer_size": 1000},
                  backends={"sbx": "sbx:TD3"}),
        AlgoEntry("cto-rl", "stable_baselines3:PPO", "on_policy",
                  "CTO-RL: PPO + imitation of the CTO buffer (paper 000; bench/ctorl)",
                  smoke={"n_envs": 1, "n_steps": 64, "batch_size": 64, "n_epochs": 1},
                  env_wrapper="bench.ctorl:wrap_env", extra_keys="bench.ctorl:HYPERPARAMS",
                  families=("laikago",), validator="bench.ctorl:validate"),
    ]
}


# --- issue 30: the rest of the MuJoCo locomotion set, and sb3-contrib's strongest methods.
# Tuned lines: bench/hyperparams/tuned.yaml (rl-baselines3-zoo); reference scores:
# bench/data/reference_scores.yaml.  Episodes of 1000 steps, so the MuJoCo defaults of the
# other suite envs (every 10 000 steps x 5 episodes).
ENVS.update({
    e.id: e
    for e in [
        EnvEntry("Ant-v5", "mujoco", eval_freq=10_000, eval_episodes=5, distance_key="x_position",
                 description="MuJoCo 3-D quadruped, 105-dim obs, 8 torques"),
        EnvEntry("Humanoid-v5", "mujoco", eval_freq=10_000, eval_episodes=5, distance_key="x_position",
                 description="MuJoCo 3-D humanoid, 348-dim obs, 17 torques"),
        EnvEntry("Swimmer-v5", "mujoco", eval_freq=10_000, eval_episodes=5, distance_key="x_position",
                 description="MuJoCo planar 3-link swimmer, 8-dim obs, 2 torques"),
    ]
})

_OFF_POLICY_SMOKE = {"learning_starts": 100, "batch_size": 32, "buffer_size": 1000}

ALGOS.update({
    a.name: a
    for a in [
        AlgoEntry("tqc", "sb3_contrib:TQC", "off_policy",
                  "truncated quantile critics: SAC with distributional critics (sb3-contrib)",
                  search_space="sac", smoke=dict(_OFF_POLICY_SMOKE), backends={"sbx": "sbx:TQC"}),
        AlgoEntry("crossq", "sb3_contrib:CrossQ", "off_policy",
                  "CrossQ: SAC with batch-normalised critics and no target network (sb3-contrib)",
                  smoke=dict(_OFF_POLICY_SMOKE), backends={"sbx": "sbx:CrossQ"}),
        # zoo's `ppo_lstm`; its policy keeps LSTM states across steps, reset at episode starts
        AlgoEntry("ppo-lstm", "sb3_contrib:RecurrentPPO", "on_policy", "recurrent PPO, LSTM policy (sb3-contrib)",
                  search_space="ppo", policy="MlpLstmPolicy", smoke={"n_steps": 64, "batch_size": 64, "n_epochs": 1}),
    ]
})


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
