"""CTO from running starts harvested from a policy (``bench cto --starts HARVEST``; issue 28, step 2).

The robust objective of :mod:`bench.cto.robust` with its starts taken from a harvest
(:mod:`bench.cto.harvest`) instead of perturbed standing starts:

* **objective**: each CMA-ES generation g of stage k draws K = ``--perturbations`` starts without
  replacement from the stage height's ``opt`` set (``default_rng([seed, k, 1, g])``); the mean
  v2 objective over them (every termination penalised);
* **selection**: the generation's best candidate is measured on the fixed ``select`` set and must
  succeed from the ``nominal`` start, whose trajectory the buffer stores (as robust.py);
* **validation**: the ``val`` set, seen by nothing in the optimisation, measured when the buffer is
  written (``val_rate``) and by the table (:func:`harvest_table`, ``python -m bench.cto.running``);
* **initial mean** of stage 0 (:func:`fitted_mean`): keyframes fitted by least squares to the
  policy's own next actions from the nominal start (for ``gait="phase"`` the left-leg delay is
  chosen on a grid, the knots by ``numpy.linalg.lstsq`` at each delay), so generation 0 moves like
  the policy; later stages warm-start from the previous stage's best, as CTO does. The policy's
  actions change every 30 ms step and a 0.15 s keyframe fit leaves an RMS error of ~0.5 (their own
  RMS is ~0.6), so ``--start-base policy`` instead adds the keyframes to the nominal start's own
  next policy actions (:func:`base_actions`; initial mean 0: generation 0 *is* the policy's jump).

The buffer (schema 3) stores each stage's nominal start (``start_state``, ``start_warmstart``,
``start_prev_action``, ``start_sensordata``), so a replay through ``env.step`` restores it first
(:meth:`bench.cto.buffer.Buffer.replay`) and the imitation wrapper reads the trajectory as before.
Hand-written, like robust.py (no library does open-loop evaluation from stored MuJoCo states).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bench.cto.robust import RobustEvaluator, success_from_starts
from bench.cto.trajectory import CHANNELS, knots_to_actions
from bench.errors import UserError, parser_flags

START_ARRAYS = ("start_state", "start_warmstart", "start_prev_action", "start_sensordata")
PHASE_GRID = np.round(np.arange(0.0, 4.0001, 0.05), 2)  # left-leg delay in knots, for the fit


def load_for(cfg):
    """The config's harvest, checked against the run (env id, block frame)."""
    from bench.cto import harvest as hv

    h = hv.load(cfg.starts)
    if h.manifest["env_id"] != cfg.env_id:
        raise UserError(f"starts {cfg.starts} was harvested on {h.manifest['env_id']}, not {cfg.env_id}; "
                        f"pass the task and env_version of the harvest or harvest again",
                        settings=["starts", "task", "env_version"])
    if abs(h.manifest["cto_x"] - cfg.x) > 1e-12:
        raise UserError(f"starts {cfg.starts} is in the frame of a block at {h.manifest['cto_x']:g} m, "
                        f"not x {cfg.x:g}", settings=["starts", "x"])
    n = len(h.indices("opt"))
    if cfg.perturbations > n:
        raise UserError(f"perturbations {cfg.perturbations} is more than the {n} opt starts of {cfg.starts}",
                        settings=["perturbations"])
    return h


def nominal_start(cfg, height: float) -> tuple:
    """(state, warmstart, prev_action, sensordata) of the nominal start at ``height``."""
    h = load_for(cfg)
    k = h.stage_of(height)
    i = int(h.indices("nominal")[0])
    return tuple(h.arrays[n][k, i].copy() for n in ("state", "warmstart", "prev_action", "sensordata"))


def base_actions(cfg, height: float) -> np.ndarray | None:
    """``--start-base policy``: the nominal start's next policy actions over the horizon (zeros after
    their end), which the keyframes are added to; None for ``fit``."""
    if cfg.start_base != "policy":
        return None
    h = load_for(cfg)
    k, i = h.stage_of(height), int(h.indices("nominal")[0])
    L = min(int(h.arrays["policy_length"][k, i]), cfg.horizon_steps)
    base = np.zeros((cfg.horizon_steps, 12))
    base[:L] = h.arrays["policy_actions"][k, i, :L]
    return base


class HarvestEvaluator(RobustEvaluator):
    """:class:`RobustEvaluator` whose starts are harvested running states (module docstring)."""

    def __init__(self, cfg, k: int, height: float):
        from bench.cto.evaluator import Evaluator

        self.harvest = load_for(cfg)
        self.hk = self.harvest.stage_of(height)
        self.cfg, self.k = cfg, k
        Evaluator.__init__(self, cfg.task, height, cfg.x, cfg.par, cfg.workers, cfg.env_version)
        self.opts = {"height": float(height), "x": float(cfg.x)}
        self.target = float(cfg.target)
        self.ro.initial_state = self.harvest.start(self.hk, int(self.harvest.indices("nominal")[0]))
        self.base = base_actions(cfg, height)
        self.pool = self.harvest.indices("opt")
        self.set_generation(0)
        self.select_starts = self.harvest.starts(self.hk, "select")

    def set_generation(self, g: int) -> None:
        rng = np.random.default_rng([self.cfg.seed, self.k, 1, g])
        idx = rng.choice(self.pool, self.cfg.perturbations, replace=False)
        self.starts = [self.harvest.start(self.hk, int(i)) for i in idx]


def fit_keyframes(actions: np.ndarray, par) -> tuple[np.ndarray, float]:
    """Least-squares keyframes whose actions best match ``actions`` (L, 12), L <= horizon, and the
    RMS error of the fit (action units). ``gait="phase"``: the delay from :data:`PHASE_GRID`."""
    L = min(len(actions), par.horizon_steps)
    y = np.asarray(actions[:L], dtype=np.float64).ravel()
    nk = par.n_knots * CHANNELS
    best = None
    for ph in (PHASE_GRID if par.gait == "phase" else [None]):
        eye = np.eye(nk)
        if ph is not None:
            eye = np.hstack([eye, np.full((nk, 1), ph)])
        basis = knots_to_actions(eye, par)[:, :L].reshape(nk, -1).T  # (L*12, nk), linear: 0 -> 0
        w, *_ = np.linalg.lstsq(basis, y, rcond=None)
        x = w if ph is None else np.append(w, ph)
        rms = float(np.sqrt(np.mean((knots_to_actions(x, par)[:L].ravel() - y) ** 2)))
        if best is None or rms < best[1]:
            best = (x, rms)
    return best


def fitted_mean(cfg, k: int, height: float, log=print) -> np.ndarray:
    """Stage k's initial mean: keyframes fitted to the policy's next actions from the nominal start."""
    h = load_for(cfg)
    hk, i = h.stage_of(height), int(h.indices("nominal")[0])
    L = int(h.arrays["policy_length"][hk, i])
    x, rms = fit_keyframes(h.arrays["policy_actions"][hk, i, :L], cfg.par)
    log(f"stage {k} h {height:.2f}: initial mean fitted to the policy's {L} next actions, rms {rms:.3f}"
        + (f", left-leg delay {x[-1]:g} knots" if cfg.par.gait == "phase" else ""))
    return x


def _plan(cfg, r) -> np.ndarray:
    a, base = knots_to_actions(r.best_params, cfg.par), base_actions(cfg, r.height)
    return a if base is None else np.clip(a + base, -1.0, 1.0)


def add_harvest_robustness(cfg, results, man: dict, A: dict, workers: int = 1) -> None:
    """Schema 3: each stage's plan, its nominal start, and its success rate from the harvest's
    select and val starts, in the buffer arrays and manifest."""
    from envs.laikago import OpenLoopRollout

    h = load_for(cfg)
    M = len(results)
    A.update(robust_objective=np.zeros(M), robust_rate=np.zeros(M), val_rate=np.zeros(M),
             plan=np.stack([_plan(cfg, r) for r in results]))
    for n in START_ARRAYS:
        A[n] = np.stack([nominal_start(cfg, r.height)[START_ARRAYS.index(n)] for r in results])
    from bench.cto.evaluator import make_env

    env = make_env(cfg.task, cfg.env_version)
    try:
        for k, r in enumerate(results):
            st = man["stages"][k]
            env.reset(seed=man["reset_seed"], options=st["reset_options"])
            hk = h.stage_of(r.height)
            with OpenLoopRollout(env, nthread=workers) as ro:
                task = env.unwrapped.current_task
                so = success_from_starts(ro, task, A["plan"][k], h.starts(hk, "select"))
                sv = success_from_starts(ro, task, A["plan"][k], h.starts(hk, "val"))
            A["robust_objective"][k], A["robust_rate"][k], A["val_rate"][k] = r.best_objective, so.mean(), sv.mean()
            st.update(robust_objective=float(r.best_objective), success_rate_opt=float(so.mean()),
                      success_rate_val=float(sv.mean()), val_successes=int(sv.sum()), val_trials=len(sv))
    finally:
        env.close()
    hm = h.manifest
    man["robustness"] = {
        "starts": "harvested running states (bench.cto.harvest)", "harvest": Path(cfg.starts).as_posix(),
        "harvest_npz_sha256": hm["npz_sha256"], "harvest_run": hm.get("run"), "d_m": hm["d"],
        "sets": hm["sets"], "start_base": cfg.start_base, "perturbations": cfg.perturbations,
        "select_trials": len(h.indices("select")),
        "val_trials": len(h.indices("val")), "target": cfg.target,
        "stored_starts": "start_* = each stage's nominal start; robust_rate / val_rate = success from the select / "
                         "val sets",
        "seeds": "stage k generation g: K opt starts drawn by numpy default_rng([seed, k, 1, g])", "seed": cfg.seed}


def harvest_table(buf, harvest, which: str = "val", workers: int = 1):
    """Per stage: success of the stored plan from the harvest's ``which`` starts at the stage's
    height, beside the baselines from the same starts: the policy closed loop (its own rollout),
    each start's own next policy actions replayed open loop (``own_open_loop_rate``: differs from
    closed loop only by the frame translation's rounding), the nominal start's policy actions open
    loop (``nominal_policy_rate``) and the keyframes fitted to them (``fit_rate``, stage 0's initial mean)."""
    import pandas as pd

    from bench.cto.trajectory import Parametrisation
    from envs.laikago import OpenLoopRollout

    pp = buf.manifest["parametrisation"]
    par = Parametrisation(pp["horizon_steps"], pp["knot_steps"], pp.get("gait", "symmetric"))
    env = buf.make_env()
    rows = []
    try:
        for k in range(len(buf)):
            st = buf.manifest["stages"][k]
            hk = harvest.stage_of(float(buf.heights[k]))
            env.reset(seed=buf.manifest["reset_seed"], options=st["reset_options"])
            idx, starts, A = harvest.indices(which), harvest.starts(hk, which), harvest.arrays
            i0 = int(harvest.indices("nominal")[0])
            nominal = A["policy_actions"][hk, i0, : int(A["policy_length"][hk, i0])]
            with OpenLoopRollout(env, nthread=workers) as ro:
                task = env.unwrapped.current_task
                rate = lambda acts, sts=starts: float(success_from_starts(ro, task, acts, sts).mean())  # noqa: E731
                s = success_from_starts(ro, task, buf.plan(k), starts)
                own = np.mean([rate(A["policy_actions"][hk, i, : int(A["policy_length"][hk, i])],
                                    [harvest.start(hk, i)]) for i in idx])
                base = {"own_open_loop_rate": float(own), "nominal_policy_rate": rate(nominal),
                        "fit_rate": rate(knots_to_actions(fit_keyframes(nominal, par)[0], par))}
            rows.append({"task": buf.task, "stage": k, "height": float(buf.heights[k]), "starts": which,
                         "trials": len(s), "successes": int(s.sum()), "success_rate": float(s.mean()),
                         "policy_closed_loop_rate": float(A["policy_success"][hk, idx].mean()), **base,
                         "nominal_success": bool(buf.arrays["is_success"][k])})
    finally:
        env.close()
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    """``python -m bench.cto.running --buffer B --starts H --reports DIR``: the harvested-start table."""
    import time

    from bench.cto import harvest as hv
    from bench.cto.buffer import load_buffer
    from bench.io import atomic_write_csv, atomic_write_json, atomic_write_text, ensure_writable_dir
    from bench.provenance import command_line, git_commit, now_iso, package_versions
    from bench.report.metrics import wilson_interval

    ap = argparse.ArgumentParser(prog="python -m bench.cto.running", description=main.__doc__)
    ap.add_argument("--buffer", type=Path, required=True)
    ap.add_argument("--starts", type=Path, required=True, help="a harvest folder (python -m bench.cto.harvest)")
    ap.add_argument("--sets", nargs="+", default=["val"], choices=("nominal", "opt", "select", "val"))
    ap.add_argument("--reports", type=Path, required=True)
    a = ap.parse_args(argv)
    try:
        buf, h = load_buffer(a.buffer), hv.load(a.starts)
        if buf.env_id != h.manifest["env_id"]:
            raise UserError(f"buffer {a.buffer} is for {buf.env_id}, harvest {a.starts} for {h.manifest['env_id']}")
        for x in buf.arrays["x"]:
            if abs(float(x) - h.manifest["cto_x"]) > 1e-12:
                raise UserError(f"buffer {a.buffer} has block x {float(x):g}, harvest {a.starts} x "
                                f"{h.manifest['cto_x']:g}")
        [h.stage_of(float(z)) for z in buf.heights]
        ensure_writable_dir(a.reports, "--reports")
    except UserError as exc:
        print(f"error: {exc.shown(parser_flags(ap))}", file=__import__("sys").stderr)
        return 2
    t0 = time.time()
    import pandas as pd

    df = pd.concat([harvest_table(buf, h, w) for w in a.sets], ignore_index=True)
    df["lower"], df["upper"] = wilson_interval(df.successes.to_numpy(), df.trials.to_numpy())
    df["meets_target"] = df.success_rate >= 0.8 - 1e-12
    stem = a.reports / f"{buf.task}_harvest_robustness"
    atomic_write_csv(stem.with_suffix(".csv"), df)
    atomic_write_json(stem.with_suffix(".json"), {
        "buffer": a.buffer.as_posix(), "starts": a.starts.as_posix(), "harvest_npz_sha256": h.manifest["npz_sha256"],
        "d_m": h.manifest["d"], "sets": a.sets, "target": 0.8, "wall_s": round(time.time() - t0, 1),
        "versions": package_versions(), "git_commit": git_commit(), "measured": now_iso(), "command": command_line()})
    lines = [f"# Success from harvested running starts: {buf.task} ({a.buffer.as_posix()}, {buf.env_id})", "",
             f"Open-loop replay of each stage's plan from states harvested {h.manifest['d']:g} m before the block "
             f"(`{a.starts.as_posix()}`), beside the policy's rates from the same starts (closed loop; each start's "
             "own next actions open loop; the nominal start's policy actions open loop; the keyframes fitted to those, "
             "stage 0's initial mean).", "",
             "| stage | height (m) | starts | successes / trials | rate | 95 % interval | >= 0.80 | policy closed loop "
             "| own actions open loop | nominal's policy actions | fitted initial mean |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r.stage} | {r.height:.2f} | {r.starts} | {r.successes} / {r.trials} | {r.success_rate:.2f} | "
              f"{r.lower:.2f}-{r.upper:.2f} | {'yes' if r.meets_target else 'no'} | {r.policy_closed_loop_rate:.2f} "
              f"| {r.own_open_loop_rate:.2f} | {r.nominal_policy_rate:.2f} | {r.fit_rate:.2f} |"
              for r in df.itertuples()]
    atomic_write_text(stem.with_suffix(".md"), "\n".join(lines) + "\n")
    print(stem.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
