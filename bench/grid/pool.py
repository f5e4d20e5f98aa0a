"""``bench train --seeds`` and the grid's seeds: ``parse_seeds`` and ``train_specs`` /
``train_many``, which run through the suite's one process runner (:func:`bench.procs.run_jobs`,
re-exported here with :class:`bench.procs.Job` for the grid's engines and older imports).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from bench.errors import UserError
from bench.procs import Job, run_jobs  # noqa: F401 - the runner (Job: public here too)


def parse_seeds(text: str, name: str = "seeds", unique: bool = False) -> list[int]:
    """``"0-4"`` -> [0..4]; ``"0,3,7"``; ``"2"``.  ``name`` names the input in errors; ``unique``:
    a seed named twice is an error (a grid), else the seeds are deduplicated (``bench train``)."""
    seeds: list[int] = []
    try:
        for part in str(text).split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds.extend(range(lo, hi + 1))
            elif part:
                seeds.append(int(part))
    except ValueError:
        raise UserError(f"{name} must look like 0-4 or 0,2,5, got '{text}'", settings=[name]) from None
    if not seeds or min(seeds) < 0:
        raise UserError(f"{name} must name non-negative seeds, got '{text}'", settings=[name])
    twice = sorted({s for s in seeds if seeds.count(s) > 1})
    if unique and twice:
        raise UserError(f"{name} names seed {twice[0]} more than once ('{text}'); name each seed once",
                        settings=[name])
    return sorted(set(seeds))


# ----------------------------------------------------------------- bench train --seeds
def _train_one(spec) -> dict[str, Any]:
    from bench.train import train

    return train(spec).manifest


def train_many(spec, seeds: list[int], workers: int) -> list[tuple[int, str, dict | None, str | None]]:
    """Train ``spec`` for each seed, ``workers`` processes at a time (1 torch thread each)."""
    return train_specs([replace(spec, seed=s) for s in seeds], workers)


def train_specs(specs: list, workers: int) -> list[tuple[int, str, dict | None, str | None]]:
    """Train every spec, ``workers`` processes at a time; failures are reported, not fatal.

    Every spec is validated (names, hyperparameters, existing folders) before any
    process starts, so bad input fails at once with nothing written.  A worker
    that dies fails only its own run, with the reason in its manifest.
    Returns ``(seed, run_dir, manifest or None, error or None)`` per spec.
    """
    from bench.grid.state import mark_failed
    from bench.preflight import check_spec
    from bench.runfolder import RunFolder
    from bench.train import run_dir_for

    if workers < 1:
        raise UserError(f"workers must be >= 1, got {workers}", settings=["workers"])
    specs = [replace(s, progress=s.progress and workers == 1,
                     torch_threads=1 if workers > 1 else s.torch_threads) for s in specs]
    for s in specs:
        check_spec(s)
        RunFolder(run_dir_for(s)).check_new(s.resume, s.force)
    results: list[tuple[int, str, dict | None, str | None]] = []

    def report(spec, manifest, err) -> None:
        rd = run_dir_for(spec)
        results.append((spec.seed, str(rd), manifest, err))
        if len(specs) == 1 and workers == 1:
            return
        tag = f"{spec.env} {spec.algo} seed {spec.seed}"
        if err:
            print(f"{tag}: FAILED {err}", flush=True)
        else:
            print(f"{tag}: {manifest['status']} {manifest['steps_done']} steps in "
                  f"{manifest['wall_time_s']:.1f} s -> {rd}", flush=True)

    def done(job: Job, ok: bool, payload: Any) -> None:
        spec = job.args[0]
        if not ok and payload.startswith("worker "):
            mark_failed(run_dir_for(spec), spec, payload)
        report(spec, payload if ok else None, None if ok else payload)

    run_jobs([Job(i, "bench.grid.pool:_train_one", (s,)) for i, s in enumerate(specs)], workers, done,
             in_process=True)  # one worker: in this process
    return results
