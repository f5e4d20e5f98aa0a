"""Synthetic run folders and episodes tables that follow CONTRIBUTING.md exactly.

For tests and for the speed measurement (:mod:`bench.report.perf`): returns are
drawn from known formulas so tests can compare the report's numbers with values
computed directly from the files.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bench.runfolder import RunFolder


def write_run(root: str | Path, env: str, algo: str, seed: int, steps, returns, *,
              episodes_per_eval: int | None = None, status: str = "complete", timesteps: int | None = None,
              lengths=None) -> Path:
    """Write ``<root>/<env>/<algo>/seed<seed>/`` with a manifest and eval.csv.

    ``returns``: shape (len(steps), episodes_per_eval), one row per evaluation.
    """
    import pandas as pd

    run_dir = Path(root) / env / algo / f"seed{seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    returns = np.asarray(returns, dtype=float)
    if returns.ndim == 1:
        returns = returns[:, None]
    n_ep = returns.shape[1] if episodes_per_eval is None else episodes_per_eval
    steps = list(steps)
    rows = []
    for i, t in enumerate(steps):
        for e in range(n_ep):
            rows.append(dict(timesteps=int(t), episode=e, **{"return": returns[i, e]},
                             length=int(lengths[i, e]) if lengths is not None else 1000))
    pd.DataFrame(rows, columns=["timesteps", "episode", "return", "length"]).to_csv(run_dir / "eval.csv", index=False)
    budget = int(timesteps if timesteps is not None else (steps[-1] if steps else 0))
    manifest = dict(
        schema=1, env=env, algo=algo, seed=int(seed), preset="synthetic", hyperparams={},
        timesteps=budget, steps_done=int(steps[-1]) if steps else 0,
        eval_freq=int(steps[1] - steps[0]) if len(steps) > 1 else budget, eval_episodes=n_ep, status=status,
        versions={"python": "synthetic"}, git_commit=None, host="synthetic", started="2025-01-01T00:00:00",
        finished="2025-01-01T01:00:00" if status == "complete" else None, wall_time_s=3600.0,
        steps_per_s=budget / 3600.0, command="synthetic",
    )
    RunFolder(run_dir).manifest_path.write_text(json.dumps(manifest, indent=2))
    return run_dir


def learning_curve(steps, final: float, start: float, rate: float = 3.0):
    """A saturating curve from ``start`` to ``final`` over ``steps``."""
    steps = np.asarray(steps, dtype=float)
    frac = steps / steps.max()
    return start + (final - start) * (1.0 - np.exp(-rate * frac))


def make_suite(root: str | Path, envs: dict[str, tuple[float, float]], algos: dict[str, float], seeds,
               *, n_evals: int = 20, eval_freq: int = 10_000, episodes_per_eval: int = 5,
               noise: float = 0.05, rng_seed: int = 0) -> list[Path]:
    """A grid of complete runs: ``envs`` maps env id -> (random, reference) return,
    ``algos`` maps algo -> skill (final mean normalised score).  Each run's final
    return is random + skill * (reference - random) * (1 + seed noise), plus episode noise.
    """
    rng = np.random.default_rng(rng_seed)
    steps = [eval_freq * (i + 1) for i in range(n_evals)]
    paths = []
    for env, (lo, hi) in envs.items():
        for algo, skill in algos.items():
            for s in seeds:
                final = lo + skill * (hi - lo) * (1 + noise * rng.standard_normal())
                mean = learning_curve(steps, final, lo)
                ret = mean[:, None] + noise * abs(hi - lo) * rng.standard_normal((n_evals, episodes_per_eval))
                paths.append(write_run(root, env, algo, s, steps, ret, timesteps=steps[-1]))
    return paths


def make_episodes(path: str | Path, envs, algos: dict[str, float], seeds, *, param: str = "height",
                  values=None, episodes_per_value: int = 10, rng_seed: int = 0):
    """An episodes.csv as ``bench evaluate --sweep height=0:0.4:0.05`` writes it.

    Success probability falls with the parameter: p = skill * (1 - value / (max + 0.1)).
    Returns the DataFrame (also written to ``path``).
    """
    import pandas as pd

    rng = np.random.default_rng(rng_seed)
    values = np.round(np.arange(0.0, 0.4 + 1e-9, 0.05), 2) if values is None else np.asarray(values)
    rows = []
    for env in envs:
        for algo, skill in algos.items():
            for s in seeds:
                ep = 0
                for v in values:
                    p = skill * (1 - v / (values.max() + 0.1))
                    for _ in range(episodes_per_value):
                        ok = bool(rng.random() < p)
                        rows.append(dict(env=env, algo=algo, seed=s, run_dir=f"{env}/{algo}/seed{s}", episode=ep,
                                         **{"return": 100.0 * ok + rng.normal()}, length=500, is_success=ok,
                                         **{param: float(v)}))
                        ep += 1
    df = pd.DataFrame(rows)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(path, index=False)
    return df
