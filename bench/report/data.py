"""Load run folders and episodes tables for the report, listing what is broken.

The run-folder contract (CONTRIBUTING.md): ``<runs>/<env_id>/<algo>/seed<k>/``
with a manifest and ``eval.csv`` (one row per evaluation episode:
``timesteps, episode, return, length``).  Nothing here raises on a broken run:
each problem becomes one row of the ``problems`` table and the run is left out
(a run whose status is ``running`` is kept only when ``include_incomplete``).

Only a missing or unreadable ``runs`` folder, or an unreadable episodes table,
is a :class:`bench.errors.UserError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from bench.errors import UserError
from bench.evaluate import COUNTED_STATUSES
from bench.paths import resolve_recorded
from bench.runfolder import MANIFEST, SEED_DIR, ManifestError, RunFolder, candidate_runs

EVAL_COLUMNS = ("timesteps", "episode", "return", "length")
CURVE_COLUMNS = ("env", "algo", "seed", "timesteps", "episode", "return", "length", "is_success")
#: is_success: 1/0 per evaluation episode where eval.csv has it (envs reporting info["is_success"]), else NaN
PROBLEM_COLUMNS = ("run_dir", "env", "algo", "seed", "kind", "problem")
#: kind: broken (left out), incomplete (left out), missing (no folder), used (a warning; the run is used)
EPISODE_FIXED_COLUMNS = ("env", "algo", "seed", "run_dir", "episode", "return", "length", "distance", "is_success")
MANIFEST_KEYS = ("env", "algo", "seed", "status")


def _rate(manifest: dict) -> float | None:
    """Env steps per wall-clock second over all of a run's sessions (None when unknown)."""
    steps, wall = manifest.get("steps_done"), manifest.get("wall_time_s")
    try:
        return round(float(steps) / float(wall), 1) if steps and wall and float(wall) > 0 else None
    except (TypeError, ValueError):
        return None


@dataclass
class RunSet:
    """What :func:`load_runs` found.

    ``runs``: one row per usable run (env, algo, seed, run_dir, status, timesteps,
    steps_done, wall_time_s, steps_per_s, n_evals, last_timesteps; steps_per_s = steps_done / wall_time_s,
    periodic evaluations and checkpoints included).  ``curves``: the union of
    their ``eval.csv`` with env, algo, seed added.  ``problems``: one row per
    broken, incomplete, duplicate or missing run, or warning about a used run
    (run_dir, env, algo, seed, kind, problem; kind in broken, incomplete, missing, used).
    """

    runs: "object"
    curves: "object"
    problems: "object"
    root: Path = field(default_factory=Path)
    skipped_tuning: int = 0  #: run folders under tune-*/ folders, not loaded


def _ids_from_path(run_dir: Path, root: Path) -> tuple[str | None, str | None, int | None]:
    parts = run_dir.relative_to(root.parent).parts if run_dir == root else run_dir.relative_to(root).parts
    env = parts[-3] if len(parts) >= 3 else None
    algo = parts[-2] if len(parts) >= 2 else None
    m = SEED_DIR.match(parts[-1]) if parts else None
    return env, algo, (int(m.group(1)) if m else None)


def _read_manifest(run_dir: Path) -> tuple[dict | None, str | None]:
    folder = RunFolder(run_dir)
    if not folder.has_manifest():
        return None, f"no {MANIFEST}"
    try:
        manifest = folder.read_manifest()
    except ManifestError as exc:
        cause = exc.cause
        detail = f"{type(cause).__name__}: {str(cause)[:80]}" if cause is not None else "not a JSON object"
        return None, f"unreadable {MANIFEST} ({detail})"
    missing = [k for k in MANIFEST_KEYS if k not in manifest]
    if missing:
        return None, f"{MANIFEST} lacks {', '.join(missing)}"
    try:
        manifest["seed"] = int(manifest["seed"])
    except (TypeError, ValueError):
        return None, f"{MANIFEST} seed is not an integer ({manifest['seed']!r})"
    return manifest, None


def _unknown_entry(env: str, algo: str) -> str | None:
    """Why a manifest's env or algorithm is not one the suite knows (None when both are):
    its scores could not be normalised, its budget not read, its model not loaded."""
    from bench.registry import get_algo, get_env

    for lookup, name, what in ((get_env, env, "env"), (get_algo, algo, "algorithm")):
        try:
            lookup(name)
        except UserError as exc:
            return f"manifest names an unknown {what} ({' '.join(str(exc).split())[:160]})"
    return None


def _read_eval(run_dir: Path):
    import numpy as np
    import pandas as pd

    path = run_dir / "eval.csv"
    if not path.is_file():
        return None, "no eval.csv"
    try:
        df = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return None, "empty eval.csv"
    except (OSError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        return None, f"unreadable eval.csv ({type(exc).__name__})"
    missing = [c for c in ("timesteps", "return") if c not in df.columns]
    if missing:
        return None, f"eval.csv lacks column(s) {', '.join(missing)}"
    if df.empty:
        return None, "empty eval.csv (header only, no evaluation yet)"
    success = (df["is_success"].map({True: 1.0, False: 0.0, "True": 1.0, "False": 0.0})  # 1/0 hash as True/False
               if "is_success" in df.columns else None)
    for col in EVAL_COLUMNS:
        if col not in df.columns:
            df[col] = float("nan")
        df[col] = pd.to_numeric(df[col], errors="coerce")
    df = df[list(EVAL_COLUMNS)].assign(is_success=success if success is not None else float("nan"))
    bad = df["timesteps"].isna() | ~np.isfinite(df["return"].to_numpy(dtype=float))
    if bad.all():
        return None, "eval.csv has no finite returns"
    if bad.any():
        df = df[~bad]
    return df, (f"eval.csv: dropped {int(bad.sum())} row(s) with non-finite values" if bad.any() else None)


def load_runs(runs_dir: str | Path, include_incomplete: bool = False) -> RunSet:
    """Read every run folder under ``runs_dir``; never raises on a broken run.

    A run is usable when its manifest is readable, its status is one of
    :data:`bench.evaluate.COUNTED_STATUSES` (``complete``, ``stopped``; or ``running`` with
    ``include_incomplete``) and its eval.csv has at least
    one finite row.  Two folders with the same (env, algo, seed): the first in
    path order is used, the other listed.  Missing runs are the (env, algo, seed)
    combinations of the grid spanned by what was found (every env x every algo x
    every seed) that no folder provides; they are listed, not invented.
    """
    import pandas as pd

    root = Path(runs_dir)
    if not root.is_dir():
        raise UserError(f"runs folder {root} does not exist; pass runs the folder that `bench train --out` wrote",
                        settings=["runs"])
    runs, curves, problems = [], [], []
    seen: dict[tuple, Path] = {}
    candidates, n_tuning = candidate_runs(root)
    for run_dir in candidates:
        p_env, p_algo, p_seed = _ids_from_path(run_dir, root)
        rel = run_dir.name if run_dir == root else str(run_dir.relative_to(root))
        manifest, err = _read_manifest(run_dir)
        if err:
            problems.append((rel, p_env, p_algo, p_seed, "broken", err))
            continue
        env, algo, seed = str(manifest["env"]), str(manifest["algo"]), manifest["seed"]
        unknown = _unknown_entry(env, algo)
        if unknown:
            problems.append((rel, env, algo, seed, "broken", unknown))
            continue
        status = manifest.get("status")
        if status not in COUNTED_STATUSES and not (include_incomplete and status == "running"):
            steps = manifest.get("steps_done")
            budget = manifest.get("timesteps")
            detail = f" at {steps}/{budget} steps" if steps is not None and budget is not None else ""
            problems.append((rel, env, algo, seed, "incomplete" if status == "running" else "broken",
                             f"status {status!r}{detail}, not {' or '.join(map(repr, COUNTED_STATUSES))}"))
            continue
        key = (env, algo, seed)
        if key in seen:
            problems.append((rel, env, algo, seed, "broken", f"duplicate of {seen[key]} (that one is used)"))
            continue
        df, err = _read_eval(run_dir)
        if df is None:
            problems.append((rel, env, algo, seed, "broken", err))
            continue
        if err:  # usable, with a warning
            problems.append((rel, env, algo, seed, "used", err))
        if status == "running":
            problems.append((rel, env, algo, seed, "used", f"status {status!r}: included (--include-incomplete)"))
        elif status != "complete":
            problems.append((rel, env, algo, seed, "used",
                             f"status {status!r} (ended early by a stop hook) at {manifest.get('steps_done')}/"
                             f"{manifest.get('timesteps')} steps: counted, as in bench evaluate"))
        seen[key] = Path(rel)
        df = df.assign(env=env, algo=algo, seed=seed)
        curves.append(df)
        runs.append(
            dict(
                env=env, algo=algo, seed=seed, run_dir=rel, status=status,
                timesteps=manifest.get("timesteps"), steps_done=manifest.get("steps_done"),
                wall_time_s=manifest.get("wall_time_s"), steps_per_s=_rate(manifest),
                n_evals=int(df["timesteps"].nunique()),
                last_timesteps=int(df["timesteps"].max()),
            )
        )
    runs_df = pd.DataFrame(runs, columns=["env", "algo", "seed", "run_dir", "status", "timesteps",
                                          "steps_done", "wall_time_s", "steps_per_s", "n_evals",
                                          "last_timesteps"])
    curves_df = (pd.concat(curves, ignore_index=True)[list(CURVE_COLUMNS)] if curves
                 else pd.DataFrame(columns=list(CURVE_COLUMNS)))
    # Missing = holes in the grid env x algo x seed spanned by every run found (usable or not).
    known = {(r[1], r[2], r[3]) for r in problems if None not in (r[1], r[2], r[3])} | set(seen)
    envs = sorted({k[0] for k in known})
    algos = sorted({k[1] for k in known})
    seeds = sorted({k[2] for k in known})
    for env in envs:
        for algo in algos:
            if not any((env, algo, s) in known for s in seeds):
                problems.append((f"{env}/{algo}", env, algo, None, "missing",
                                 "missing: no run of this algorithm on this environment"))
                continue
            for s in seeds:
                if (env, algo, s) not in known:
                    problems.append((f"{env}/{algo}/seed{s}", env, algo, s, "missing", "missing: no run folder for this seed"))
    problems_df = pd.DataFrame(problems, columns=list(PROBLEM_COLUMNS))
    problems_df["seed"] = problems_df["seed"].astype("Int64")
    return RunSet(runs=runs_df.sort_values(["env", "algo", "seed"], ignore_index=True),
                  curves=curves_df.sort_values(["env", "algo", "seed", "timesteps", "episode"], ignore_index=True),
                  problems=problems_df, root=root, skipped_tuning=n_tuning)


def load_episodes(path: str | Path):
    """Read an episodes table written by ``bench evaluate`` (see CONTRIBUTING.md)."""
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise UserError(f"episodes table {path} does not exist; run `bench evaluate` first or drop episodes_table",
                        settings=["episodes_table"]) from None
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError, OSError) as exc:
        raise UserError(f"episodes table {path} is unreadable ({type(exc).__name__}); re-run `bench evaluate`") from None
    missing = [c for c in ("env", "algo", "seed", "return") if c not in df.columns]
    if missing:
        raise UserError(f"episodes table {path} lacks column(s) {', '.join(missing)}; "
                        "it must be the episodes.csv that `bench evaluate` writes")
    if "is_success" in df.columns:
        s = df["is_success"]
        if s.dtype == object:
            s = s.astype(str).str.strip().str.lower().map({"true": 1.0, "false": 0.0, "1": 1.0, "0": 0.0,
                                                            "1.0": 1.0, "0.0": 0.0})
        df["is_success"] = pd.to_numeric(s, errors="coerce")
    df["seed"] = pd.to_numeric(df["seed"], errors="coerce").astype("Int64")
    return df


def task_parameters(episodes) -> list[str]:
    """Numeric columns of an episodes table other than the fixed ones: the task parameters."""
    import pandas as pd

    return [c for c in episodes.columns
            if c not in EPISODE_FIXED_COLUMNS and pd.api.types.is_numeric_dtype(episodes[c])
            and not pd.api.types.is_bool_dtype(episodes[c]) and episodes[c].notna().any()]


def episode_candidates(runs_dir: str | Path) -> list[Path]:
    """Where the report looks for an episodes table when --episodes is not given, in order:
    ``<runs>/episodes.csv``, ``<runs>/tables/episodes.csv`` (where ``bench grid`` writes its
    tables), ``<runs>/../reports/episodes.csv``, and where ``bench evaluate`` writes by default,
    ``bench.io.output_root()/reports/episodes.csv``."""
    from bench.io import output_root

    runs_dir = Path(runs_dir)
    out = [runs_dir / "episodes.csv", runs_dir / "tables" / "episodes.csv",
           runs_dir.parent / "reports" / "episodes.csv",
           output_root() / "reports" / "episodes.csv"]
    return list(dict.fromkeys(out))


def _covers(episodes_path: Path, runs_dir: Path) -> bool:
    """Whether an episodes table evaluated (some of) the run folders under ``runs_dir``."""
    import pandas as pd

    try:
        dirs = pd.read_csv(episodes_path, usecols=["run_dir"])["run_dir"].dropna().unique()
    except (ValueError, OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError):
        return False
    root = Path(runs_dir)
    if any(not Path(str(d)).is_absolute() and RunFolder(resolve_recorded(d, root)).has_manifest() for d in dirs):
        return True  # run_dir relative to the runs root it was evaluated from (bench.paths)
    root = root.resolve()  # older tables: absolute paths, or relative to the folder they were written from
    return any(root == Path(d).resolve() or root in Path(d).resolve().parents for d in dirs)


def default_episodes_path(runs_dir: str | Path) -> Path | None:
    """The first of :func:`episode_candidates` that exists; the last one (bench evaluate's
    default output, shared by every runs folder) only when it holds episodes of runs under
    ``runs_dir``."""
    cands = episode_candidates(runs_dir)
    for i, p in enumerate(cands):
        if p.is_file() and (i < 3 or _covers(p, Path(runs_dir))):
            return p
    return None
