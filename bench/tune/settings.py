"""What a trial needs besides its sampled hyperparameters (:class:`TuneSettings`) and the errors a
trial ends with (:class:`TrialError` and its kinds), shared by the objective and the seed runners."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.config import RunSpec


class TrialError(Exception):
    """A trial raised a real error (not divergence): it is FAILED, the study goes on."""


class SurplusTrial(TrialError):
    """The study's target was already covered by trials other workers started first."""


class SeedProcessDied(TrialError):
    """A seed's training process ended without a verdict: killed by a signal (``exitcode`` < 0:
    an interrupted session, the out-of-memory killer) or exited without one."""

    def __init__(self, seed: int, exitcode: int | None):
        super().__init__(f"seed {seed}'s process died (exit code {exitcode})")
        self.seed, self.exitcode = seed, exitcode

    def __reduce__(self):
        return type(self), (self.seed, self.exitcode)

    @property
    def by_signal(self) -> bool:
        return self.exitcode is not None and self.exitcode < 0


SURPLUS_ATTR = "surplus"


@dataclass
class TuneSettings:
    """Everything a trial needs besides its sampled hyperparameters."""

    algo: str
    env: str
    timesteps: int
    seeds: list[int]
    out: Path
    study_name: str
    preset: str = "tuned"
    eval_freq: int | None = None
    eval_episodes: int | None = None
    aggregate: str = "mean"
    window: int = 3
    keep_checkpoints: bool = False
    base_hp: dict[str, Any] = field(default_factory=dict)
    track: str | None = None  # --track mlflow: every trial run (and seed) logged (bench.track)
    tracking_uri: str | None = None
    backend: str = "sb3"  # --backend sb3|sbx: every trial's (and the final runs') implementation (bench.backend)

    def trial_dir(self, number: int) -> Path:
        return Path(self.out) / self.env / self.algo / f"tune-{self.study_name}" / f"trial{number}"

    def spec(self, seed: int, hp: dict[str, Any]) -> RunSpec:
        return RunSpec(env=self.env, algo=self.algo, seed=seed, timesteps=self.timesteps, preset=self.preset,
                       overrides=dict(hp), out=Path(self.out), eval_freq=self.eval_freq,
                       eval_episodes=self.eval_episodes, checkpoint_freq=0, checkpoint_minutes=0,
                       force=True, progress=False, torch_threads=1, track=self.track, tracking_uri=self.tracking_uri,
                       backend=self.backend)
