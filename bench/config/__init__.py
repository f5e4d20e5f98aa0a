"""Run configuration: the typed :class:`RunSpec` and hyperparameters as data.

Hyperparameters are flat mappings.  Valid keys for an algorithm are its class's
constructor arguments (read from the signature, so a new algorithm needs no
list here) plus the suite keys in :data:`SUITE_KEYS`, which the suite turns into
wrappers, ``policy_kwargs`` or schedules.  Values are plain YAML scalars, lists
and mappings; nothing is ever ``eval``-ed.

Resolution order (later wins): class defaults <- preset ``algos.<algo>`` <-
preset ``envs.<env>.<algo>`` <- ``--hyperparams FILE`` <- ``--set key=value``.

Modules: :mod:`~bench.config.ranges` (ranges and budget limits), :mod:`~bench.config.presets`,
:mod:`~bench.config.schema` (keys, coercion, resolution) and :mod:`~bench.config.sb3` (SB3 objects);
:class:`RunSpec` lives here, and every name below is importable from ``bench.config`` as before.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.config.presets import ALIASES as PRESET_ALIASES  # noqa: F401
from bench.config.presets import (DEFAULT_PRESET, PRESET_DIR, available_presets, canonical_preset, load_preset,  # noqa: F401
                                  preset_layers)
from bench.config.ranges import (BUDGET_LIMITS, MAX_EPISODES, MAX_STEPS, RANGES, Range, check_budget,  # noqa: F401
                                 check_range)
from bench.config.schema import (ACTIVATIONS, SUITE_KEYS, algo_schema, coerce_value, parse_set,  # noqa: F401
                                 read_hyperparams_file, resolve_hyperparams, resolve_with_sources, validate)
from bench.config.sb3 import LinearSchedule, model_kwargs  # noqa: F401


#: the implementations of an algorithm a run may use (bench.backend) and the experiment trackers (bench.track)
BACKENDS = ("sb3", "sbx")
TRACKERS = ("mlflow", "wandb")


def _setting(help: str, default: Any = dataclasses.MISSING, *, factory: Any = dataclasses.MISSING,
             **more: Any) -> Any:
    """A :class:`RunSpec` field with its one-line documentation ``help`` (``{field}`` names another
    field; ``bench train --help`` shows it as that field's flag) and optional ``choices``, ``metavar``
    and ``help_off`` (what a switch that turns a default-True setting off says) in its metadata."""
    return field(default=default, default_factory=factory, metadata={"help": help, **more})


@dataclass
class RunSpec:
    """Everything that defines one training run (one env, one algo, one seed).

    Each field documents itself in ``metadata["help"]``; ``bench train`` builds its flags from these
    fields (name, type, default, help: :func:`bench.commands.flags.add_spec_flags`), so a new field
    gets its flag with no edit of the command."""

    env: str = _setting("environment id (see `bench list`; any Gymnasium id works)")
    algo: str = _setting("algorithm name (see `bench list`)")
    seed: int = _setting("seed of the training env and the networks; the evaluation env gets seed + 10000", 0)
    timesteps: int = _setting("training budget in environment steps", 100_000)
    preset: str = _setting("hyperparameter preset (a YAML file in bench/hyperparams; see `bench list`)",
                           DEFAULT_PRESET)
    hyperparams_file: Path | None = _setting(
        "YAML file of hyperparameters overriding the preset (e.g. a `bench tune` best file, or an rl-zoo3 "
        "hyperparams/<algo>.yml: the env's entry)", None, metavar="FILE")
    overrides: dict[str, Any] = _setting("override one hyperparameter (repeatable; it overrides the preset and "
                                         "the file), e.g. {overrides} learning_rate=1e-3", factory=dict)
    out: Path = _setting("root of the run folders: a run goes to <out>/<env>/<algo>/seed<k> (default "
                         "$BENCH_HOME/results, or runs/results)", factory=lambda: default_results())
    eval_freq: int | None = _setting("steps between evaluations (0: none; default per env)", None)
    eval_episodes: int | None = _setting("episodes per evaluation (default per env)", None)
    checkpoint_freq: int | None = _setting("steps between checkpoints (default: the evaluation frequency, or "
                                           "50000 when evaluation is off; 0: only on the clock and at the end)",
                                           None)
    checkpoint_minutes: float = _setting("also checkpoint every this many minutes of wall clock (0: off), so an early "
                                         "kill is resumable", 5.0)
    tensorboard: bool = _setting("SB3 writes TensorBoard event files into <run>/tensorboard (needs "
                                 "`pip install tensorboard`)", False)
    resume: bool = _setting("continue an interrupted run, or extend a finished one to {timesteps}", False)
    force: bool = _setting("delete an existing run folder and start again", False)
    progress: bool = _setting("show a progress bar", True, help_off="no progress bar")
    torch_threads: int = _setting("torch intra-op threads for a single run", 1)
    track: str | None = _setting("log params, tags, evaluations and the manifest to an experiment tracker "
                                 "(mlflow: needs `pip install mlflow-skinny`, or -e .[mlflow]; wandb, offline "
                                 "unless WANDB_MODE says otherwise: needs `pip install wandb`, or -e .[wandb])",
                                 None, choices=TRACKERS)
    tracking_uri: str | None = _setting("{track}'s store: an MLflow URI (sqlite:///..., file:..., http://...) or "
                                        "a folder (an SQLite store in it), default <runs root>/mlruns; for wandb "
                                        "the folder of its wandb/ run folders, default $WANDB_DIR or <runs root>",
                                        None, metavar="URI")
    backend: str = _setting("implementation: sb3 (the registry's SB3 / sb3-contrib class) or sbx (SBX, SB3 in "
                            "JAX: sac, td3, tqc, crossq; needs `pip install sbx-rl`)", "sb3", choices=BACKENDS)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["out"] = str(self.out)
        d["hyperparams_file"] = str(self.hyperparams_file) if self.hyperparams_file else None
        return d


def default_results() -> Path:
    """Where ``bench train`` puts run folders unless told: ``<output_root>/results``."""
    from bench.io import output_root

    return output_root() / "results"
