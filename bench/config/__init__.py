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

from bench.config.presets import DEFAULT_PRESET, PRESET_DIR, available_presets, load_preset, preset_layers  # noqa: F401
from bench.config.ranges import (BUDGET_LIMITS, MAX_EPISODES, MAX_STEPS, RANGES, Range, check_budget,  # noqa: F401
                                 check_range)
from bench.config.schema import (ACTIVATIONS, SUITE_KEYS, algo_schema, coerce_value, parse_set,  # noqa: F401
                                 read_hyperparams_file, resolve_hyperparams, resolve_with_sources, validate)
from bench.config.sb3 import LinearSchedule, model_kwargs  # noqa: F401


@dataclass
class RunSpec:
    """Everything that defines one training run (one env, one algo, one seed)."""

    env: str
    """Environment id (suite entry or any registered Gymnasium id)."""
    algo: str
    """Algorithm name (see ``bench list``)."""
    seed: int = 0
    """Seed for the training env, the networks and the evaluation env (seed + 10000)."""
    timesteps: int = 100_000
    """Training budget in environment steps."""
    preset: str = DEFAULT_PRESET
    """Hyperparameter preset (a YAML file in bench/hyperparams)."""
    hyperparams_file: Path | None = None
    """YAML file of hyperparameters overriding the preset."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """Hyperparameters overriding everything (``--set``)."""
    out: Path = field(default_factory=lambda: default_results())
    """Root folder; the run goes to <out>/<env>/<algo>/seed<k> (default: ``bench.io.output_root()/results``)."""
    eval_freq: int | None = None
    """Steps between evaluations (default: the env entry's; 0 disables)."""
    eval_episodes: int | None = None
    """Episodes per evaluation (default: the env entry's)."""
    checkpoint_freq: int | None = None
    """Steps between checkpoints (default: eval_freq, or 50000 when eval is off; 0: no step trigger)."""
    checkpoint_minutes: float = 5.0
    """Also checkpoint this often on the wall clock (0: no clock trigger), so an early kill is resumable."""
    tensorboard: bool = False
    """Let SB3's logger write TensorBoard event files into <run>/tensorboard."""
    resume: bool = False
    """Continue an interrupted run, or extend a finished one to a larger budget."""
    force: bool = False
    """Delete an existing run folder and start again."""
    progress: bool = True
    """Show a progress bar."""
    torch_threads: int = 1
    """torch intra-op threads for this run."""
    track: str | None = None
    """Experiment tracker (``mlflow``: params, tags, evaluations, manifest; see bench.track), or None."""
    tracking_uri: str | None = None
    """The tracker's store (default: an SQLite store in ``bench.io.output_root()/mlruns``)."""
    backend: str = "sb3"
    """Implementation of the algorithm: ``sb3`` (the registry entry's class) or ``sbx`` (SBX, SB3 in JAX;
    see bench.backend)."""

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["out"] = str(self.out)
        d["hyperparams_file"] = str(self.hyperparams_file) if self.hyperparams_file else None
        return d


def default_results() -> Path:
    """Where ``bench train`` puts run folders unless told: ``<output_root>/results``."""
    from bench.io import output_root

    return output_root() / "results"
