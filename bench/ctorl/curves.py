"""Success rate against env steps from the training episodes (``monitor.csv`` of every train env).

``eval.csv`` records the periodic evaluations' return and length only, so the success curve comes
from SB3's Monitor files, which record ``is_success`` at the end of every training episode
(registry ``info_keywords``). Training episodes use the stochastic policy (and, with ``rsi``,
start inside the reference), so this curve is a training-time proxy, not the deterministic test
success of ``bench evaluate``.

Env steps: the train envs step in lock-step (DummyVecEnv), so an episode that ends after
``c`` steps of its own env ended at about ``n_envs * c`` steps of the run.

``python -m bench.ctorl.curves --runs DIR --out DIR [--bin 100000]`` writes
``success_vs_steps.csv`` (tidy: env, algo, seed, steps, episodes, success_rate) and one
``success_vs_steps_<env>.png`` per env (mean over seeds per algorithm, min-max band).
"""

from __future__ import annotations

import argparse
from pathlib import Path



def monitor_success(run_dir: Path, bin_steps: int = 100_000):
    """Success rate of the run's training episodes per ``bin_steps`` of env steps (tidy DataFrame)."""
    import pandas as pd

    from bench.runfolder import RunFolder

    run_dir = Path(run_dir)
    m = RunFolder(run_dir).read_manifest()
    n_envs = int((m.get("hyperparams") or {}).get("n_envs") or 1)
    parts = []
    for f in sorted(run_dir.glob("*monitor.csv")):
        d = pd.read_csv(f, skiprows=1)
        if not len(d) or "is_success" not in d:
            continue
        parts.append(pd.DataFrame({"steps": n_envs * d["l"].cumsum(), "is_success": d["is_success"].astype(float)}))
    if not parts:
        return pd.DataFrame(columns=["env", "algo", "seed", "steps", "episodes", "success_rate"])
    d = pd.concat(parts)
    d["bin"] = ((d["steps"] - 1) // bin_steps + 1) * bin_steps
    done = int(m.get("steps_done") or 0)
    if done:  # the last, partial bin ends at the run's step count
        d["bin"] = d["bin"].clip(upper=max(done, int(d["steps"].max())))
    g = d.groupby("bin").agg(episodes=("is_success", "size"), success_rate=("is_success", "mean")).reset_index()
    g = g.rename(columns={"bin": "steps"})
    g.insert(0, "seed", m["seed"])
    g.insert(0, "algo", m["algo"])
    g.insert(0, "env", m["env"])
    return g


def plot_success_vs_steps(df, ax):
    """Mean over seeds per algorithm with a min-max band; returns ``ax``."""
    for algo, sub in df.groupby("algo"):
        s = sub.groupby("steps")["success_rate"].agg(["mean", "min", "max"]).reset_index()
        (line,) = ax.plot(s["steps"], s["mean"], label=f"{algo} ({sub['seed'].nunique()} seeds)")
        ax.fill_between(s["steps"], s["min"], s["max"], color=line.get_color(), alpha=0.2)
    ax.set_xlabel("env steps")
    ax.set_ylabel("success rate of training episodes")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(loc="upper left")
    return ax


def main(argv: list[str] | None = None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from bench.runfolder import find_runs
    from bench.io import atomic_path, atomic_write_csv, ensure_writable_dir

    ap = argparse.ArgumentParser(prog="python -m bench.ctorl.curves", description=__doc__.splitlines()[0],
                                 allow_abbrev=False)
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--bin", type=int, default=100_000, help="env steps per point (default 100000)")
    a = ap.parse_args(argv)
    ensure_writable_dir(a.out)
    df = pd.concat([monitor_success(rd, a.bin) for rd in find_runs(a.runs)], ignore_index=True)
    atomic_write_csv(a.out / "success_vs_steps.csv", df)
    for env, sub in df.groupby("env"):
        fig, ax = plt.subplots(figsize=(8, 5), dpi=100)
        plot_success_vs_steps(sub, ax).set_title(env)
        with atomic_path(a.out / f"success_vs_steps_{env}.png", suffix=".png") as tmp:
            fig.savefig(tmp, format="png")
        plt.close(fig)
    print(f"{len(df)} points from {df[['env', 'algo', 'seed']].drop_duplicates().shape[0]} runs -> {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
