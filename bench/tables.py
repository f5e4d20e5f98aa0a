"""The tables of ``bench evaluate`` (and of ``bench grid``): from a tidy episodes table to
paper 001's per-test table, the aggregate table, success by task parameter, the training budget
and the skipped runs, in CSV / Markdown / LaTeX; and the swap that puts a complete set of
tables in place at once.

Pure functions of DataFrames and manifests except :func:`write_tables` and
:func:`swap_in` / :func:`recover`, which write.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from bench.errors import UserError
from bench.io import atomic_path, atomic_write_csv, atomic_write_json, atomic_write_text, read_json

STD_DDOF = 1
"""The one standard-deviation convention of every table (sample std, ``ddof=1``)."""
STD_COL = f"std (ddof={STD_DDOF})"
SEED_STD_COL = f"seed_std (ddof={STD_DDOF})"
FILESET = ".evaluate-files.json"  # the evaluate set's names (fileset_name("evaluate"))
TEST_SEED_BASE = 1_000_000
"""Test episode i of every run is reset with seed ``TEST_SEED_BASE + i`` (``bench evaluate``, the
grid's cells, ``bench record``), unless a caller passes another ``seed_base``; re-exported by
:mod:`bench.evaluate`, which plays the episodes."""


# ---------------------------------------------------------------------------- budget
def _train_freq_steps(tf) -> int:
    if isinstance(tf, (list, tuple)):  # SB3's (n, "step" | "episode")
        return max(1, int(tf[0])) if len(tf) and str(tf[-1]).startswith("step") else 0
    return max(1, int(tf or 1))


def budget_meaning(manifest: dict[str, Any]) -> dict[str, Any]:
    """What a run's training budget means, from its manifest's hyperparameters.

    On-policy: ``policy_updates`` = whole rollouts of ``n_steps x n_envs`` steps trained
    (one policy update each).  Off-policy: ``learning_starts`` (steps collected before the
    first gradient step) and ``gradient_steps`` (approximately, from ``train_freq`` and
    ``gradient_steps``).  ``meaning`` says it in words.
    """
    from bench.registry import get_algo

    hp = manifest.get("hyperparams") or {}
    kind = get_algo(manifest["algo"]).kind
    steps = int(manifest.get("steps_done") or manifest.get("timesteps") or 0)
    row: dict[str, Any] = {"kind": kind, "timesteps": manifest.get("timesteps"), "steps_done": steps,
                           "learning_starts": np.nan, "policy_updates": np.nan, "gradient_steps": np.nan}
    n_envs = int(hp.get("n_envs") or 1)
    if kind == "on_policy":
        rollout = int(hp.get("n_steps") or 2048) * n_envs
        row["policy_updates"] = steps // rollout
        row["meaning"] = f"{steps // rollout} policy updates ({rollout}-step rollouts)"
    else:
        ls = int(hp.get("learning_starts") if hp.get("learning_starts") is not None else 100)
        per = _train_freq_steps(hp.get("train_freq", 1))
        gs = int(hp.get("gradient_steps") or 1)
        collected = max(0, steps - ls)
        calls = collected // (per * n_envs) if per else 0
        grads = calls * (per * n_envs if gs < 0 else gs)
        row.update(learning_starts=ls, gradient_steps=grads)
        row["meaning"] = (f"{ls} steps before learning starts, then ~{grads} gradient steps" if collected
                          else f"no gradient step: the budget ({steps}) is not above learning_starts ({ls})")
    return row


def budget_table(manifests) -> "Any":
    """Per (env, algo): kind, budget, steps done and what they mean (:func:`budget_meaning`).

    ``manifests``: manifest dicts (the grid passes its runs'); several seeds of one
    (env, algo) are one row (``n_runs``), their steps shown as the range when they differ.
    """
    import pandas as pd

    rows = []
    for m in manifests:
        rows.append({"env": m["env"], "algo": m["algo"], **budget_meaning(m)})
    cols = ["env", "algo", "kind", "timesteps", "steps_done", "n_runs", "learning_starts", "policy_updates",
            "gradient_steps", "meaning"]
    if not rows:
        return pd.DataFrame(columns=cols)
    df = pd.DataFrame(rows)
    out = []
    for (env, algo), g in df.groupby(["env", "algo"], sort=True):
        r = g.iloc[0].to_dict()
        r["n_runs"] = len(g)
        if g["meaning"].nunique() > 1:
            r["meaning"] = "; ".join(sorted(set(g["meaning"])))
        out.append(r)
    return pd.DataFrame(out)[cols]


def budget_caption(budget) -> str:
    """One line stating a table's training budget and what it means (for the grid's and evaluate's tables)."""
    if budget is None or not len(budget):
        return ""
    steps = sorted({int(s) for s in budget["steps_done"]})
    span = f"{steps[0]}" if len(steps) == 1 else f"{steps[0]}-{steps[-1]}"
    # one part per distinct (algo, meaning); the env is named only where an algo's meaning differs by env
    rows = budget.drop_duplicates(subset=["algo", "meaning"])
    multi = rows["algo"].duplicated(keep=False)
    parts = [f"{r.algo} on {r.env}: {r.meaning}" if m else f"{r.algo}: {r.meaning}"
             for r, m in zip(rows.itertuples(), multi)]
    return f"Training budget: {span} environment steps per run ({'; '.join(parts)})."


# ------------------------------------------------------------------ table-set swap
STAGING_PREFIX = "."    # a staging folder: .<kind>.new-<unique>, one per invocation
COMPLETE = ".complete"  # written in a staging folder once its set is complete: {"kind", "names"}
KILL_HOOK = "BENCH_TEST_KILL_SWAP_AFTER"  # tests: SIGKILL this process after N moves of a swap


def fileset_name(kind: str) -> str:
    """Where ``out`` records the names of its current ``kind`` set (evaluate's: ``.evaluate-files.json``)."""
    return f".{kind}-files.json"


@contextmanager
def staged(out: Path, kind: str = "evaluate") -> Iterator[Path]:
    """A staging folder of its own in ``out`` for one table set; swapped in when the block ends.

    The caller holds ``out``'s lock (:func:`bench.lock.exclusive`).  An interrupted swap of an
    earlier invocation is finished first (:func:`recover`).  A block that raises leaves the
    current set untouched and removes its staging folder.  ``kind`` names the set (``evaluate``
    for the tables of ``bench evaluate`` and ``bench grid``, ``report`` for ``bench report``),
    so two kinds of set can share a folder without one removing the other's files.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    recover(out)
    staging = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{kind}.new-", dir=out))
    os.chmod(staging, 0o755)
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    swap_in(staging, out, kind)


def swap_in(staging: Path, out: Path, kind: str = "evaluate") -> list[Path]:
    """Move a complete set from ``staging`` into ``out``, replacing the previous ``kind`` set.

    Written by hand (no library swaps a set of files in a shared folder): the set is marked
    complete in ``staging`` first; each entry (a file, or a folder such as a report's
    ``figures/``) is then moved into ``out``; entries of the previous set that are not in the
    new one are removed; the new set's names are recorded in ``out/.<kind>-files.json``.  A kill
    during the moves leaves a complete marked staging folder, which :func:`recover` (run first
    by every writer of ``out``, and by ``bench report`` on its episodes folder) finishes moving;
    a kill before the marker leaves the previous set untouched.
    """
    staging, out = Path(staging), Path(out)
    names = sorted(p.name for p in staging.iterdir() if not p.name.startswith("."))
    atomic_write_json(staging / COMPLETE, {"kind": kind, "names": names})
    return _finish_swap(staging, out)


def _finish_swap(staging: Path, out: Path) -> list[Path]:
    marker = read_json(staging / COMPLETE)
    kind, names = ("evaluate", marker) if isinstance(marker, list) else (marker["kind"], marker["names"])
    kill_after = int(os.environ.get(KILL_HOOK) or 0)
    for i, name in enumerate(names, 1):
        src, dst = staging / name, out / name
        if src.exists() or src.is_symlink():
            if dst.is_dir() and not dst.is_symlink():
                shutil.rmtree(dst)  # a folder of the set (a report's figures/): replaced whole
            os.replace(src, dst)
        if kill_after and i == kill_after:
            import signal

            os.kill(os.getpid(), signal.SIGKILL)
    try:
        previous = read_json(out / fileset_name(kind))
    except (OSError, ValueError):
        previous = []
    for name in set(previous) - set(names):
        path = out / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)
    atomic_write_json(out / fileset_name(kind), names)
    shutil.rmtree(staging)
    return [out / n for n in names]


def staging_folders(out: Path) -> list[Path]:
    """The staging folders in ``out`` (this version's ``.<kind>.new-*`` and the older ``.evaluate.new``),
    oldest first."""
    out = Path(out)
    if not out.is_dir():
        return []
    found = [p for p in out.iterdir() if p.is_dir() and p.name.startswith(".") and
             (".new-" in p.name or p.name == ".evaluate.new")]
    return sorted(found, key=lambda p: p.stat().st_mtime)


def recover(out: Path) -> list[Path]:
    """Finish every interrupted :func:`swap_in` into ``out`` and drop incomplete staging folders.

    Run under ``out``'s lock: a staging folder found then belongs to no live writer.  Returns
    the staging folders whose swap it finished."""
    finished = []
    for staging in staging_folders(out):
        if (staging / COMPLETE).is_file():
            _finish_swap(staging, Path(out))
            finished.append(staging)
        else:
            shutil.rmtree(staging)
    return finished


# ---------------------------------------------------------------------------- tables
def test_reward_table(df, env: str):
    """Paper 001 Table 2 for one env: rows Test-1..Test-N and Mean, a column per algorithm."""
    import pandas as pd

    sub = df[df["env"] == env]
    per_test = sub.groupby(["algo", "episode"])["return"].mean().unstack("algo")
    per_test.index = [f"Test-{i + 1}" for i in per_test.index]
    mean = pd.DataFrame(per_test.mean()).T
    mean.index = [f"Mean (1-{len(per_test)})"]
    table = pd.concat([per_test, mean])
    table.index.name = "Test N"
    table.columns.name = None
    return table


def aggregate_table(df):
    """env x algo: mean and std (ddof=1) over episodes, std (ddof=1) of per-seed means, seeds,
    episodes, mean episode length, mean forward distance (NaN: the env exposes none), success rate."""
    import pandas as pd

    rows = []
    for (env, algo), g in df.groupby(["env", "algo"], sort=True):
        seed_means = g.groupby("seed")["return"].mean()
        row = {"env": env, "algo": algo, "mean": g["return"].mean(), STD_COL: g["return"].std(ddof=STD_DDOF),
               SEED_STD_COL: seed_means.std(ddof=STD_DDOF), "n_seeds": int(g["seed"].nunique()),
               "n_episodes": int(len(g)),
               "mean_length": g["length"].mean() if "length" in g else np.nan,
               "mean_distance": (pd.to_numeric(g["distance"], errors="coerce").mean()
                                 if "distance" in g else np.nan)}
        if "is_success" in g and g["is_success"].notna().any():
            row["success_rate"] = float(g["is_success"].astype(float).mean())
        rows.append(row)
    return pd.DataFrame(rows)


def success_table(df, param: str):
    import pandas as pd

    if "is_success" not in df:
        return pd.DataFrame(columns=["env", "algo", param, "success_rate", "successes", "episodes"])
    g = df.groupby(["env", "algo", param])["is_success"]
    table = pd.DataFrame({"successes": g.sum().astype(int), "episodes": g.count()}).reset_index()
    table["success_rate"] = table["successes"] / table["episodes"]
    return table[["env", "algo", param, "success_rate", "successes", "episodes"]]


def _write_formats(table, out: Path, stem: str, index: bool, caption: str, latex: bool = True,
                   floatfmt: str | tuple[str, ...] = ".1f") -> list[Path]:
    """CSV (full precision), Markdown and optionally LaTeX; ``floatfmt``: one format or one per column."""
    paths = [out / f"{stem}.csv", out / f"{stem}.md"]
    with atomic_path(paths[0]) as tmp:
        table.to_csv(tmp, index=index)
    md = table.to_markdown(index=index, floatfmt=floatfmt) if len(table) else "(empty)"
    atomic_write_text(paths[1], f"{caption}\n\n{md}\n")
    if latex:
        paths.append(out / f"{stem}.tex")
        tex = table.to_latex(index=index, float_format="%.1f", escape=True,
                             caption=caption.replace("\\", "").replace("_", r"\_").replace("%", r"\%"))
        atomic_write_text(paths[2], tex)
    return paths


def _no_distance_note(df) -> str:
    from bench.registry import get_env

    missing = []
    for env in sorted(df["env"].unique()):
        try:
            key = get_env(env).distance_key
        except UserError:
            key = None
        if key is None or "distance" not in df or df.loc[df["env"] == env, "distance"].isna().all():
            missing.append(env)
    return (f" mean_distance is NaN for {', '.join(missing)}: the env exposes no forward position."
            if missing else "")


def write_tables(df, out: Path, skipped: list[tuple[str, str]], sweep_param: str | None = None,
                 budget=None, seed_base: int | None = None) -> list[Path]:
    """The table set of ``df`` into ``out`` (a staging folder: :func:`staged`); ``seed_base``: the
    test seeds the episodes were played with (episode i: ``seed_base + i``), for the captions."""
    import pandas as pd

    seed_base = TEST_SEED_BASE if seed_base is None else int(seed_base)

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "episodes.csv"]
    atomic_write_csv(files[0], df)
    if len(df):
        # with a sweep, Table 2 and the aggregate pool every swept value
        for env in sorted(df["env"].unique()):
            table = test_reward_table(df, env)
            n_seeds = df[df["env"] == env].groupby("algo")["seed"].nunique()
            seeds_note = ", ".join(f"{a}: {n}" for a, n in n_seeds.items())
            caption = (f"Test rewards on {env} (deterministic policy, test seeds {seed_base}+i; "
                       f"value = mean over seeds of test i; seeds per algorithm: {seeds_note})")
            safe = env.replace("/", "_").replace(":", "_")
            files += _write_formats(table, out, f"test_rewards_{safe}", True, caption)
        agg = aggregate_table(df)
        files += _write_formats(agg, out, "aggregate", False,
                                f"Test return per env and algorithm: mean and {STD_COL} over all test episodes, "
                                f"{SEED_STD_COL} = std of the per-seed means; mean_length in steps; "
                                f"mean_distance = forward distance (end minus start of the env's position "
                                f"key).{_no_distance_note(df)} {budget_caption(budget)}".rstrip())
        if sweep_param:
            # the swept value to 3 decimals (0.05 m steps must not round together), the rate to 3
            files += _write_formats(success_table(df, sweep_param), out, f"success_by_{sweep_param}", False,
                                    f"Success rate by {sweep_param}", latex=False,
                                    floatfmt=("", "", ".3g", ".3f", "", ""))
    if budget is not None and len(budget):
        files += _write_formats(budget, out, "budget", False,
                                "Training budget per env and algorithm and what it means (on-policy: policy "
                                "updates; off-policy: steps before learning starts and gradient steps)",
                                latex=False)
    skipped_df = pd.DataFrame(skipped, columns=["run_dir", "reason"])
    files += _write_formats(skipped_df, out, "skipped", False, "Runs that were not evaluated, with the reason",
                            latex=False)
    return files
