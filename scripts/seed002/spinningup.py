#!/usr/bin/env python3
"""Read Spinning Up's published MuJoCo benchmark curves off their SVG figures.

Spinning Up (openai/spinningup) publishes its benchmark only as matplotlib SVG plots.
This script reads the figures from a local (bare) git mirror of that repository, maps
SVG coordinates to data coordinates from the axis ticks, identifies each algorithm's
mean curve by its legend colour and interpolates the mean return at fixed step counts.
Nothing from Spinning Up's code is used; only its figures are read.

Figures read (all at the mirror's HEAD):
  * docs/images/bench/bench_{halfcheetah,hopper,walker}.svg  -- the 2018 launch
    figures (Tensorflow-1 implementations, -v2 envs, 3 seeds for the on-policy
    algorithms).  These are the figures named in the brief; HEAD's bench.rst no longer
    shows them.
  * docs/images/plots/pyt/pytorch_{halfcheetah,hopper,walker2d}_performance.svg and
    docs/images/plots/tf1/tensorflow_{...}_performance.svg -- the figures HEAD's
    bench.rst shows (2020 PyTorch update, -v3 envs, 10 seeds).

Outputs spinningup.csv (env, algo, implementation, steps, mean_return) next to this file.

Usage: python3 spinningup.py [--repo /path/to/openai+spinningup/repo] [--out DIR]
stdlib + numpy + pandas only.
"""
import argparse
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd

REPO = "openai+spinningup/repo"  # the bare mirror of openai/spinningup (pass --repo for another place)
REPORT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                      "reports", "seed002")  # spinningup.{csv,md} go there
STEPS = [100_000, 200_000, 300_000, 500_000, 1_000_000, 3_000_000]
MAX_TICK_RESIDUAL_PX = 0.5
SVG = "{http://www.w3.org/2000/svg}"

# (env, implementation label, path in openai/spinningup)
FIGURES = [
    ("HalfCheetah", "tf1_2018_v2", "docs/images/bench/bench_halfcheetah.svg"),
    ("Hopper", "tf1_2018_v2", "docs/images/bench/bench_hopper.svg"),
    ("Walker2d", "tf1_2018_v2", "docs/images/bench/bench_walker.svg"),
    ("HalfCheetah", "pytorch_2020_v3", "docs/images/plots/pyt/pytorch_halfcheetah_performance.svg"),
    ("Hopper", "pytorch_2020_v3", "docs/images/plots/pyt/pytorch_hopper_performance.svg"),
    ("Walker2d", "pytorch_2020_v3", "docs/images/plots/pyt/pytorch_walker2d_performance.svg"),
    ("HalfCheetah", "tf1_2020_v3", "docs/images/plots/tf1/tensorflow_halfcheetah_performance.svg"),
    ("Hopper", "tf1_2020_v3", "docs/images/plots/tf1/tensorflow_hopper_performance.svg"),
    ("Walker2d", "tf1_2020_v3", "docs/images/plots/tf1/tensorflow_walker2d_performance.svg"),
]


def git(repo, *args):
    return subprocess.run(["git", "-C", repo, *args], check=True,
                          capture_output=True).stdout.decode()


def head_commit(repo):
    return git(repo, "rev-parse", "HEAD").strip()


def parse_svg(text):
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    parser.feed(text)
    return parser.close()


def comments(elem):
    """Comment texts directly under elem (matplotlib writes each text's string so)."""
    return [c.text.strip() for c in elem if c.tag is ET.Comment]


def all_comments(elem):
    return [c.text.strip() for c in elem.iter() if c.tag is ET.Comment]


def to_float(s):
    s = s.replace("\u2212", "-").replace(",", "")
    return float(s)


def path_points(d):
    """Vertices of an M/L polyline path 'M x y L x y ...' as an (n, 2) array."""
    toks = re.findall(r"[MLZz]|-?\d+(?:\.\d+)?(?:e-?\d+)?", d)
    pts, i = [], 0
    while i < len(toks):
        t = toks[i]
        if t in "MLZz":
            i += 1
            continue
        pts.append((float(toks[i]), float(toks[i + 1])))
        i += 2
    return np.array(pts)


def style_of(elem, key):
    st = elem.get("style", "")
    m = re.search(key + r":(#[0-9a-fA-F]{6})", st)
    return m.group(1).lower() if m else None


def find_group(root, gid):
    for g in root.iter(SVG + "g"):
        if g.get("id") == gid:
            return g
    raise KeyError(gid)


def tick_positions(axis_group, which):
    """[(label_value, pixel)] from the tick groups of a matplotlib axis.

    The pixel position comes from the grid line (seaborn style) or, without grid,
    from the tick-mark <use> element."""
    out = []
    for tick in axis_group:
        if not (tick.get("id") or "").startswith(which + "tick_"):
            continue
        label = None
        for sub in tick:
            if (sub.get("id") or "").startswith("text_"):
                cs = comments(sub)
                if cs:
                    label = cs[0]
        pix = None
        for sub in tick:
            if not (sub.get("id") or "").startswith("line2d_"):
                continue
            p = sub.find(SVG + "path")
            if p is not None and p.get("d"):
                pts = path_points(p.get("d"))
                pix = pts[0, 0] if which == "x" else pts[0, 1]
                break
            u = sub.find(SVG + "use")
            if u is not None:
                pix = float(u.get("x") if which == "x" else u.get("y"))
                break
        if label is None or pix is None:
            continue
        out.append((to_float(label), pix))
    return out


def axis_scale(axis_group):
    """Multiplier written by matplotlib as the axis offset text (e.g. '1e6')."""
    mult, offset = 1.0, 0.0
    for sub in axis_group:
        if not (sub.get("id") or "").startswith("text_"):
            continue
        for c in comments(sub):
            c2 = c.replace("\u2212", "-")
            if re.fullmatch(r"1e[+-]?\d+", c2):
                mult = float(c2)
            elif re.fullmatch(r"[+-]\d+(\.\d+)?(e[+-]?\d+)?", c2):
                offset = float(c2)
    return mult, offset


def fit_axis(ticks, mult, offset, name):
    """Linear map data -> pixel from >= 2 ticks; check every tick within tolerance."""
    if len(ticks) < 2:
        raise ValueError(f"{name}: fewer than 2 ticks")
    vals = np.array([v * mult + offset for v, _ in ticks])
    pix = np.array([p for _, p in ticks])
    a, b = np.polyfit(vals, pix, 1)  # pix = a*val + b
    resid = np.abs(a * vals + b - pix)
    if resid.max() > MAX_TICK_RESIDUAL_PX:
        raise ValueError(f"{name}: tick fit residual {resid.max():.3g} px")
    return a, b, resid.max(), len(ticks)


def read_figure(text):
    root = parse_svg(text)
    ax = find_group(root, "axes_1")
    xa = find_group(ax, "matplotlib.axis_1")
    ya = find_group(ax, "matplotlib.axis_2")
    xm, xo = axis_scale(xa)
    ym, yo = axis_scale(ya)
    xt = tick_positions(xa, "x")
    yt = tick_positions(ya, "y")
    ax_, bx, rx, nx = fit_axis(xt, xm, xo, "x")
    ay, by, ry, ny = fit_axis(yt, ym, yo, "y")

    # legend: line2d with a stroked path, followed by a text whose comment is the name
    leg = find_group(ax, "legend_1")
    legend, colour = {}, None
    for sub in leg:
        gid = sub.get("id") or ""
        if gid.startswith("line2d_"):
            p = sub.find(SVG + "path")
            if p is not None:
                colour = style_of(p, "stroke")
        elif gid.startswith("text_") and colour is not None:
            name = comments(sub)[0]
            if colour in legend:
                raise ValueError(f"legend colour {colour} used twice")
            legend[colour] = name
            colour = None

    # curves: top-level line2d groups of the axes with a clipped stroked path
    curves = {}
    for sub in ax:
        gid = sub.get("id") or ""
        if not gid.startswith("line2d_"):
            continue
        p = sub.find(SVG + "path")
        if p is None or p.get("clip-path") is None:
            continue
        c = style_of(p, "stroke")
        if c not in legend:
            continue
        if legend[c] in curves:
            raise ValueError(f"two curves with colour {c}")
        pts = path_points(p.get("d"))
        x = (pts[:, 0] - bx) / ax_
        y = (pts[:, 1] - by) / ay
        curves[legend[c]] = (x, y, pts)

    # bands: PolyCollection fills; mid-line of the band should be the mean curve
    bands = {}
    for sub in ax:
        if not (sub.get("id") or "").startswith("PolyCollection_"):
            continue
        p = sub.find(SVG + "path")
        c = style_of(p, "fill")
        if c in legend:
            bands[legend[c]] = path_points(p.get("d"))

    info = dict(x_ticks=nx, y_ticks=ny, x_resid_px=rx, y_resid_px=ry,
                y_per_px=abs(1 / ay), x_per_px=abs(1 / ax_), xmap=(ax_, bx), ymap=(ay, by))
    return curves, bands, info


def band_edges(band_pts):
    """The two edges of a fill_between polygon, each sorted by x.

    matplotlib writes M (x0, y2_0) L (x0, y1_0) ... (xn, y1_n) (xn, y2_n) ... (x0, y2_0)."""
    bx = band_pts[:, 0]
    at_end = np.flatnonzero(bx == bx.max())
    e1 = band_pts[1:at_end[0] + 1]
    e2 = band_pts[at_end[-1]:][::-1]
    return e1, e2


def band_mid(band_pts, xq):
    """Mid-line of the band (mean of the two edges) at pixel x positions xq."""
    e1, e2 = band_edges(band_pts)
    return 0.5 * (np.interp(xq, e1[:, 0], e1[:, 1]) + np.interp(xq, e2[:, 0], e2[:, 1]))


def band_midline_error(curve_pts, band_pts):
    """Max |curve - band mid-line| in px at the curve's vertices."""
    e1, e2 = band_edges(band_pts)
    cx, cy = curve_pts[:, 0], curve_pts[:, 1]
    lo, hi = max(e1[0, 0], e2[0, 0]), min(e1[-1, 0], e2[-1, 0])
    m = (cx >= lo) & (cx <= hi)
    return float(np.max(np.abs(band_mid(band_pts, cx[m]) - cy[m]))) if m.any() else float("nan")


def value_at(xs, ys, s):
    """Linear interpolation of the curve at step s; no extrapolation except a 0.5 %
    slack at the right end (the 2018 figures stop at 2.99M: 3M is read there)."""
    if s < xs[0] or s > xs[-1] * 1.005:
        return float("nan")
    return float(np.interp(s, xs, ys))


def fmt(v):
    return "-" if not np.isfinite(v) else f"{v:.0f}"


def write_note(path, commit, df, ck, cross):
    impl_src = {
        "tf1_2018_v2": "`docs/images/bench/bench_{halfcheetah,hopper,walker}.svg`",
        "pytorch_2020_v3": "`docs/images/plots/pyt/pytorch_{halfcheetah,hopper,walker2d}_performance.svg`",
        "tf1_2020_v3": "`docs/images/plots/tf1/tensorflow_{halfcheetah,hopper,walker2d}_performance.svg`",
    }
    L = []
    L.append("# Spinning Up benchmark curves, read off the published SVG figures\n")
    L.append(f"Source: [openai/spinningup](https://github.com/openai/spinningup) at commit "
             f"`{commit}` (HEAD of the local mirror), files:\n")
    L.append(f"* `tf1_2018_v2`: {impl_src['tf1_2018_v2']} -- the figures of the 2018 launch "
             "(commit fc75b23). Only the Tensorflow-1 code existed then; legend names are plain "
             "`vpg, trpo, ppo, ddpg, sac, td3`. The launch `bench.rst` (fc75b23) says: "
             "HalfCheetah/Hopper/Walker2d **-v2**, **3 seeds** for VPG/TRPO/PPO and 10 for "
             "DDPG/TD3/SAC, on-policy networks (64, 32) tanh, 4000 env steps per batch, "
             "off-policy networks (400, 300) relu, minibatch 100. HEAD's `bench.rst` no longer "
             "shows these figures.")
    L.append(f"* `pytorch_2020_v3`, `tf1_2020_v3`: {impl_src['pytorch_2020_v3']} and "
             f"{impl_src['tf1_2020_v3']} -- the figures HEAD's `docs/spinningup/bench.rst` shows "
             "(PyTorch update, commit 2092113, Jan 2020): **-v3** envs, **10 seeds** for all "
             "algorithms, on-policy (64, 32) tanh, 4000 steps per batch, off-policy (256, 256) "
             "relu. The PyTorch figures have no TRPO (Spinning Up has no PyTorch TRPO).")
    L.append("\nBoth setups: performance of the on-policy algorithms = average return of the "
             "trajectories in the batch collected at each epoch (training batch, stochastic "
             "policy); off-policy = 10 test episodes of the deterministic (SAC: mean) policy every "
             "10k steps. Curves = mean over seeds (std-dev band shaded); the 2020 bench.rst adds "
             "that curves are smoothed over a window of 11 epochs.\n")
    L.append("## Method and verified precision\n")
    L.append("`scripts/seed002/spinningup.py` parses each SVG (stdlib XML + numpy), takes tick "
             "labels from matplotlib's XML comments and tick positions from the grid lines, "
             "applies the axis multiplier comment (`1e6` on x), and fits a linear pixel<->data "
             "map per axis (5-6 x ticks, 5-7 y ticks). "
             f"Largest tick residual over all 9 figures: x {ck.x_resid_px.max():.1e} px, "
             f"y {ck.y_resid_px.max():.1e} px (the 6-decimal rounding of the SVG); 1 px is "
             f"{ck.y_per_px.min():.0f}-{ck.y_per_px.max():.0f} return units, so the mapping "
             "error is < 1e-4 return. Each mean curve is the `line2d` whose stroke colour is "
             "the legend entry's colour (all colours unique). Cross-check: the mid-line of the "
             "same-colour std band (`PolyCollection`) equals the curve at every curve vertex to "
             f"{ck.band_mid_err_px.max():.1e} px, and every curve vertex lies on the band's "
             "epoch grid. matplotlib simplified the drawn lines (fewer vertices than epochs); "
             "reading the band mid-line (full epoch resolution) at the target steps instead "
             f"changes the values by at most {cross['max_abs']:.1f} return, i.e. < 0.25 px "
             f"(median {cross['median_abs']:.2f}); the CSV keeps the line's values. Values are linear interpolations between "
             "epoch points (4000 steps on-policy, 10000 off-policy). The 2018 figures' x axis "
             "ends at 2.99M, so their '3M' value is the last drawn point (2.992M on-policy, "
             "2.99M off-policy); the 2020 figures reach 3.0M. So the read-off is exact for what "
             "the figures plot to well under 1 return; the real uncertainty is the seed spread "
             "(the std bands are hundreds to thousands wide) and the 11-epoch smoothing.\n")
    L.append("## Mean return at 300k and 3M steps\n")
    algos = ["VPG", "TRPO", "PPO", "DDPG", "TD3", "SAC"]
    for impl in ["tf1_2018_v2", "pytorch_2020_v3", "tf1_2020_v3"]:
        t = df[df.implementation == impl]
        have = [a for a in algos if a in set(t.algo)]
        L.append(f"### `{impl}`\n")
        L.append("| env | steps | " + " | ".join(have) + " |")
        L.append("|---|---|" + "---|" * len(have))
        for env in ["HalfCheetah", "Hopper", "Walker2d"]:
            for s in [300_000, 3_000_000]:
                vals = []
                for a in have:
                    v = t[(t.env == env) & (t.algo == a) & (t.steps == s)].mean_return
                    vals.append(fmt(v.iloc[0]) if len(v) else "-")
                L.append(f"| {env} | {s // 1000}k | " + " | ".join(vals) + " |"
                         if s < 1_000_000 else f"| {env} | 3M | " + " | ".join(vals) + " |")
        L.append("")
    L.append("All six step counts (100k, 200k, 300k, 500k, 1M, 3M) are in "
             "`reports/seed002/spinningup.csv`.\n")
    L.append("## Sanity check against the team notes' shared/reference-results.md\n")
    def get(impl, env, a, s=3_000_000):
        return float(df[(df.implementation == impl) & (df.env == env) & (df.algo == a)
                        & (df.steps == s)].mean_return.iloc[0])
    refs = [("HalfCheetah", "VPG", 632), ("Hopper", "VPG", 815), ("Walker2d", "VPG", 471),
            ("HalfCheetah", "PPO", 3262)]
    L.append("| env | algo | reference (3M) | pytorch_2020_v3 | tf1_2020_v3 | tf1_2018_v2 |")
    L.append("|---|---|---|---|---|---|")
    for env, a, r in refs:
        vs = [get(i, env, a) for i in ["pytorch_2020_v3", "tf1_2020_v3", "tf1_2018_v2"]]
        L.append(f"| {env} | {a} | {r} | " + " | ".join(
            f"{v:.0f} ({100 * (v - r) / r:+.1f} %)" for v in vs) + " |")
    tr = get("tf1_2020_v3", "HalfCheetah", "TRPO")
    L.append(f"| HalfCheetah | TRPO | 1984 (TF1) | - | {tr:.0f} ({100 * (tr - 1984) / 1984:+.1f} %) "
             f"| {get('tf1_2018_v2', 'HalfCheetah', 'TRPO'):.0f} |")
    L.append("\nThe reference values agree within 0.1 % with the **2020 PyTorch figures** "
             "(`plots/pyt`; TRPO with the 2020 TF1 figure), not with the three "
             "`docs/images/bench/` figures the brief named: those are the 2018 launch figures "
             "(TF1 code, -v2 envs, 3 on-policy seeds), whose HalfCheetah VPG/PPO end far lower "
             "(about 430 and 1950). The gap comes from different runs (2018 TF1 code on -v2 envs "
             "with 3 on-policy seeds vs the 2020 PyTorch code on -v3 with 10 seeds), not from "
             "the read-off: all figures pass the same tick and band checks. Quote the 2020 "
             "PyTorch numbers as \"Spinning Up\" and name the figure.\n")
    open(path, "w").write("\n".join(L))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repo", default=REPO, help="openai/spinningup git dir (bare ok)")
    ap.add_argument("--out", default=REPORT, help="output folder")
    args = ap.parse_args(argv)

    commit = head_commit(args.repo)
    rows, checks, diffs = [], [], []
    for env, impl, path in FIGURES:
        text = git(args.repo, "show", f"HEAD:{path}")
        curves, bands, info = read_figure(text)
        (axx, bxx), (ayy, byy) = info.pop("xmap"), info.pop("ymap")
        for algo, (x, y, pts) in curves.items():
            band = bands.get(algo)
            mid_err = band_midline_error(pts, band) if band is not None else float("nan")
            checks.append(dict(env=env, implementation=impl, algo=algo, path=path,
                               first_step=x.min(), last_step=x.max(), vertices=len(x),
                               band_mid_err_px=mid_err, **info))
            order = np.argsort(x)
            xs, ys = x[order], y[order]
            for s in STEPS:
                v = value_at(xs, ys, s)
                if band is not None and np.isfinite(v):
                    sq = min(s, xs[-1])
                    vb = (band_mid(band, np.array([axx * sq + bxx]))[0] - byy) / ayy
                    diffs.append(abs(vb - v))
                rows.append(dict(env=env, algo=algo.upper(), implementation=impl,
                                 steps=s, mean_return=round(v, 1)))
    df = pd.DataFrame(rows, columns=["env", "algo", "implementation", "steps", "mean_return"])
    out_csv = os.path.join(args.out, "spinningup.csv")
    df.to_csv(out_csv, index=False)

    ck = pd.DataFrame(checks)
    cross = dict(max_abs=float(np.max(diffs)), median_abs=float(np.median(diffs)))
    pd.set_option("display.width", 200)
    print(f"mirror HEAD {commit}")
    print(ck[["env", "implementation", "algo", "x_ticks", "y_ticks", "x_resid_px",
              "y_resid_px", "y_per_px", "first_step", "last_step", "vertices",
              "band_mid_err_px"]].to_string(index=False))
    print("curve vs band mid-line at target steps (return):", cross)
    out_md = os.path.join(args.out, "spinningup.md")
    write_note(out_md, commit, df, ck, cross)
    print(f"wrote {out_csv} ({len(df)} rows), {out_md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
