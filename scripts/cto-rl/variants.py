"""Success by height per ablation variant, with Wilson 95 % intervals, from `bench evaluate`'s
episodes.csv files (whose aggregate tables group by algorithm, and every variant is cto-rl).

A variant is named by the folder above the env folder in each row's run_dir
(.../ablation/<variant>/<env>/<algo>/seed<k>; .../campaign/<env>/<algo>/seed<k> -> campaign-<algo>),
with the run's step count (manifest) appended, e.g. rsi@503808.

  python scripts/cto-rl/variants.py --episodes A.csv [B.csv ...] --out DIR
writes variants.csv (tidy: variant, height, successes, episodes, rate, lo, hi) and variants.md
(one row per height, one column per variant: successes/episodes [lo, hi] in %).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

Z = 1.959963984540054


def wilson(k: int, n: int) -> tuple[float, float]:
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1 + Z * Z / n
    c = (p + Z * Z / (2 * n)) / d
    h = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def variant_of(run_dir: str) -> str:
    from bench.runfolder import RunFolder

    p = Path(run_dir)
    above = p.parents[2].name
    name = f"campaign-{p.parents[0].name}" if above == "campaign" else above
    try:
        steps = RunFolder(p).read_manifest()["steps_done"]  # ManifestError (a ValueError): missing or unreadable
        return f"{name}@{steps}"
    except (KeyError, ValueError):
        return name


def plot(t, out: Path) -> None:
    """success_by_height_<env>.png: rate against height per variant, Wilson 95 % bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for env, te in t.groupby("env"):
        fig, ax = plt.subplots(figsize=(7, 4))
        vs = list(dict.fromkeys(te["variant"]))
        for j, (v, g) in enumerate(te.groupby("variant", sort=False)):
            dx = (j - (len(vs) - 1) / 2) * 0.004
            ax.errorbar(g["height"] + dx, g["rate"], yerr=[g["rate"] - g["lo"], g["hi"] - g["rate"]],
                        marker="o", ms=3, capsize=2, lw=1, label=v)
        ax.set_xlabel("block height (m)")
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"{env}: success by height (Wilson 95 %)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / f"success_by_height_{env}.png", dpi=120)
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=Path, nargs="+", required=True)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    eps = pd.concat([pd.read_csv(f) for f in a.episodes], ignore_index=True)
    eps["variant"] = [variant_of(r) for r in eps["run_dir"]]
    rows = []
    for (env, v, h), g in eps.groupby(["env", "variant", "height"], sort=False):
        k, n = int(g["is_success"].sum()), len(g)
        lo, hi = wilson(k, n)
        rows.append({"env": env, "variant": v, "height": round(float(h), 4), "successes": k, "episodes": n,
                     "rate": k / n, "lo": lo, "hi": hi})
    t = pd.DataFrame(rows).sort_values(["env", "variant", "height"])
    a.out.mkdir(parents=True, exist_ok=True)
    t.to_csv(a.out / "variants.csv", index=False)
    lines = []
    for env, te in t.groupby("env"):
        cells = te.assign(cell=[f"{r.successes}/{r.episodes} [{100 * r.lo:.0f}, {100 * r.hi:.0f}]"
                                for r in te.itertuples()])
        wide = cells.pivot(index="height", columns="variant", values="cell")
        # pooled over the heights >= 0.1 m (the ones a sprint alone does not always clear)
        pool = te[te["height"] >= 0.1 - 1e-9].groupby("variant")[["successes", "episodes"]].sum()
        pool_all = te.groupby("variant")[["successes", "episodes"]].sum()
        lines.append(f"### {env}\n")
        lines.append("successes / episodes per height [Wilson 95 % interval, %]\n")
        lines.append(wide.reset_index().to_markdown(index=False) + "\n")
        pooled = {v: f"{int(r.successes)}/{int(r.episodes)} [{100 * wilson(int(r.successes), int(r.episodes))[0]:.0f}, "
                     f"{100 * wilson(int(r.successes), int(r.episodes))[1]:.0f}]" for v, r in pool.iterrows()}
        lines.append("pooled over heights >= 0.1 m: " + "; ".join(f"{v} {s}" for v, s in pooled.items()) + "\n")
        lines.append("pooled over all heights: " + "; ".join(
            f"{v} {int(r.successes)}/{int(r.episodes)}" for v, r in pool_all.iterrows()) + "\n")
    (a.out / "variants.md").write_text("\n".join(lines))
    plot(t, a.out)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
