"""The closed-loop residual gate: CMA-ES on a residual added to a trained policy's actions (issue 28).

Open-loop CTO plans from running starts do not generalise across starts (``bench cto --starts``:
0/32 unseen starts at 0.25 m), because one plan cannot fit every gait phase. Here the trained
policy stays in the loop and CMA-ES (the ``cmaes`` package, as :mod:`bench.cto.optimize`) only
shapes the jump: the env action at control step t after a harvested start is

    a_t = clip(pi(o_t) + r_t, -1, 1),

``pi`` the run's final model on VecNormalize-normalised observations, deterministic (as ``bench
evaluate`` and :mod:`bench.cto.harvest` load it), and ``r_t`` a **time-indexed residual**:
``keyframes`` free keyframes of all 12 joints, ``knot_steps`` control steps apart from the start,
linearly interpolated (:func:`bench.cto.trajectory._interp`) to a last keyframe fixed at zero, and
zero after it (``keyframes * knot_steps`` steps, default 5 x 8 = 40 steps = 1.2 s: from 1 m before
the block to landing). The zero vector is the policy alone, bit for bit (tested).

Objective (minimised): the mean over K starts, drawn per generation g from the harvest's ``opt``
set (``default_rng([seed, 2, g])``; ``--fixed-starts``: g = 0, the same K in every generation), of CTO v2's task objective (:func:`bench.cto.trajectory.objective`,
``-(R + 100 success - 30 terminated)``, every termination penalised) over ``horizon`` closed-loop
steps (default: the harvest's horizon, 60). Selection: every ``select_every`` generations and at the
end, the CMA-ES mean is measured on the fixed ``select`` set; the stored residual is the best of those
by (successes, objective), the zero residual (generation 0) among them. Gate: success from the 32
unseen ``val`` starts with the stored residual, against the policy alone from the same starts.

Hand-written (no library runs CMA-ES over a residual on an SB3 policy from stored MuJoCo states).

    python -m bench.cto.residual --run RUN --harvest DIR --height H --out DIR
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from bench.cto.trajectory import CHANNELS, _interp, objective
from bench.errors import UserError

GATE_RATE, GATE_POLICY_MAX = 0.8, 0.3  # pass: >= 80 % with the residual where the policy alone is <= 30 %


@dataclass(frozen=True)
class ResidualPlan:
    """``keyframes`` free keyframes, ``knot_steps`` apart, then a zero keyframe; zero after.
    ``channels="joints"``: all 12 joints; ``"sagittal"``: CTO's 4 channels (front hip, front knee,
    rear hip, rear knee; :mod:`bench.cto.trajectory`) added to the left and the right leg alike,
    abduction 0 (the policy keeps its own asymmetric gait; a quarter of the dimension)."""

    keyframes: int = 5
    knot_steps: int = 8
    channels: str = "joints"

    @property
    def width(self) -> int:
        return 12 if self.channels == "joints" else CHANNELS

    @property
    def dim(self) -> int:
        return self.keyframes * self.width

    @property
    def window(self) -> int:
        return self.keyframes * self.knot_steps

    def actions(self, x: np.ndarray, steps: int) -> np.ndarray:
        """(dim,) parameters -> (steps, 12) residual actions (exact zeros from ``window`` on)."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.dim,):
            raise ValueError(f"expected {self.dim} residual parameters, got shape {x.shape}")
        kn = np.vstack([x.reshape(self.keyframes, self.width), np.zeros((1, self.width))])
        r = _interp(kn, np.arange(steps) / self.knot_steps)
        if self.channels == "joints":
            return r
        out = np.zeros((steps, 12))
        for leg in range(4):  # FR, FL, RR, RL: hip and knee of the leg's pair (front: 0, 1; rear: 2, 3)
            out[:, 3 * leg + 1: 3 * leg + 3] = r[:, (0, 1)] if leg < 2 else r[:, (2, 3)]
        return out


class PolicyActor:
    """The run's deterministic action for one observation, equal to ``model.predict`` (tested) at
    less than half its cost: the normalised observation, the policy's distribution mode, clipped to
    the action space, without predict's per-call checks."""

    def __init__(self, run):
        import torch as th

        self.th, self.run, self.pol = th, run, run.model.policy
        self.pol.set_training_mode(False)
        self.low, self.high = run.model.action_space.low, run.model.action_space.high

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        with self.th.no_grad():
            t = self.th.as_tensor(self.run.normalize(obs)[None]).float()
            a = self.pol.get_distribution(t).get_actions(deterministic=True)
        return np.clip(a.numpy().reshape(-1, 12), self.low, self.high)[0]


def make_env(run):
    """The run's env as :func:`bench.cto.harvest.harvest` builds it (evaluation wrapper, no aids)."""
    from bench.registry import get_algo, get_env

    entry = get_env(run.manifest["env"])
    return get_algo(run.manifest["algo"]).wrap_env(entry.make(), run.manifest.get("hyperparams") or {}, entry,
                                                   training=False)


def rollout(actor, env, harvest, k: int, i: int, x: float, residual: np.ndarray | None, horizon: int) -> dict:
    """Policy (+ residual, (horizon, 12) or None) closed loop from start i of harvest stage k, block at x."""
    from bench.cto.harvest import restore

    A = harvest.arrays
    obs = restore(env, A["state"][k, i], A["warmstart"][k, i], A["prev_action"][k, i], harvest.heights[k], x,
                  A["sensordata"][k, i])
    ret, succ, term, acts = 0.0, False, False, []
    for t in range(horizon):
        a = actor(obs)
        if residual is not None:
            a = np.clip(a + residual[t], -1.0, 1.0)
        acts.append(a)
        obs, r, term, trunc, info = env.step(a)
        ret, succ = ret + r, bool(info["is_success"])
        if term or trunc:
            break
    return {"return": ret, "success": succ, "terminated": bool(term), "length": len(acts), "actions": np.array(acts)}


def evaluate(actor, env, harvest, k: int, idx, x: float, residual, horizon: int) -> tuple[np.ndarray, np.ndarray, int]:
    """(objective per start, success per start, env steps) from the starts ``idx``."""
    eps = [rollout(actor, env, harvest, k, int(i), x, residual, horizon) for i in idx]
    res = SimpleNamespace(returns=np.array([e["return"] for e in eps]), is_success=np.array([e["success"] for e in eps]),
                          terminated=np.array([[e["terminated"]] for e in eps]))
    return objective(res, penalise_any_termination=True), res.is_success, sum(e["length"] for e in eps)


@dataclass
class GateConfig:
    height: float
    generations: int = 60
    popsize: int = 12
    k: int = 8  # opt starts per generation
    keyframes: int = 5
    knot_steps: int = 8
    channels: str = "joints"  # or "sagittal" (ResidualPlan)
    sigma0: float = 0.2
    select_every: int = 10
    horizon: int | None = None  # default: the harvest's
    seed: int = 0
    fixed_starts: bool = False  # the same K opt starts in every generation (drawn with g = 0), as robust.py

    @property
    def plan(self) -> ResidualPlan:
        return ResidualPlan(self.keyframes, self.knot_steps, self.channels)


def opt_starts(pool: np.ndarray, cfg: GateConfig, g: int) -> np.ndarray:
    """Generation g's K opt starts: ``default_rng([seed, 2, g])`` (g = 0 throughout with ``fixed_starts``)."""
    return np.random.default_rng([cfg.seed, 2, 0 if cfg.fixed_starts else g]).choice(pool, cfg.k, replace=False)


def optimise(run, harvest, cfg: GateConfig, log=print) -> dict:
    """CMA-ES over the residual (module docstring); the summary with the measured gate numbers."""
    from cmaes import CMA

    k, x, T = harvest.stage_of(cfg.height), float(harvest.manifest["cto_x"]), cfg.horizon
    plan, actor, env = cfg.plan, PolicyActor(run), make_env(run)
    opt_pool, sel, val = harvest.indices("opt"), harvest.indices("select"), harvest.indices("val")
    t0, c0, steps, history = time.time(), time.process_time(), 0, []

    def on(idx, xs):
        nonlocal steps
        f, s, n = evaluate(actor, env, harvest, k, idx, x, None if xs is None else plan.actions(xs, T), T)
        steps += n
        return f, s

    def select(g, mean):
        f, s = on(sel, mean)
        cand.append({"generation": g, "select_successes": int(s.sum()), "select_objective": float(f.mean()),
                     "params": mean.copy()})
        log(f"h {cfg.height:.2f} gen {g:3d}: CMA mean on select {int(s.sum())}/{len(sel)}, objective {f.mean():.1f}")

    try:
        cma = CMA(mean=np.zeros(plan.dim), sigma=cfg.sigma0, population_size=cfg.popsize, seed=cfg.seed)
        cand: list = []
        select(0, np.zeros(plan.dim))
        for g in range(cfg.generations):
            idx = opt_starts(opt_pool, cfg, g)
            xs = [cma.ask() for _ in range(cma.population_size)]
            fs = [on(idx, xi) for xi in xs]
            cma.tell([(xi, float(f.mean())) for xi, (f, _) in zip(xs, fs)])
            rates = [float(s.mean()) for _, s in fs]
            history.append({"generation": g, "best_objective": min(float(f.mean()) for f, _ in fs),
                            "mean_objective": float(np.mean([f.mean() for f, _ in fs])),
                            "best_success_rate": max(rates), "mean_success_rate": float(np.mean(rates)),
                            "env_steps": steps, "wall_s": round(time.time() - t0, 1)})
            if (g + 1) % cfg.select_every == 0 or g + 1 == cfg.generations:
                select(g + 1, np.array(cma.mean))
        best = max(cand, key=lambda c: (c["select_successes"], -c["select_objective"]))
        _, s_pol = on(val, None)
        f_res, s_res = on(val, best["params"])
    finally:
        env.close()
    wall, cpu = time.time() - t0, time.process_time() - c0
    pol_rate, res_rate = float(s_pol.mean()), float(s_res.mean())
    return {
        "kind": "cto-residual-gate", "height": float(cfg.height), "settings": {**asdict(cfg), "horizon": T,
                                                                              "window_steps": plan.window, "dim": plan.dim},
        "val_trials": len(val), "policy_val_successes": int(s_pol.sum()), "policy_val_rate": pol_rate,
        "residual_val_successes": int(s_res.sum()), "residual_val_rate": res_rate,
        "residual_val_objective": float(f_res.mean()),
        "harvest_policy_val_successes": int(harvest.arrays["policy_success"][k, val].sum()),
        "gate_pass": bool(res_rate >= GATE_RATE - 1e-12 and pol_rate <= GATE_POLICY_MAX + 1e-12),
        "stored": {"generation": best["generation"], "select_successes": best["select_successes"],
                   "select_trials": len(sel), "select_objective": best["select_objective"],
                   "params": best["params"].tolist(), "max_abs": float(np.abs(best["params"]).max())},
        "select_history": [{kk: v for kk, v in c.items() if kk != "params"} for c in cand],
        "evaluations": cfg.generations * cfg.popsize, "env_steps": steps, "wall_s": round(wall, 1),
        "cpu_s": round(cpu, 1), "steps_per_wall_s": round(steps / wall, 1), "steps_per_cpu_s": round(steps / cpu, 1),
        "history": history,
    }


def table(s: dict) -> str:
    st = s["stored"]
    return "\n".join([
        f"# Closed-loop residual gate at {s['height']:.2f} m", "",
        "| height (m) | policy alone, val | policy + residual, val | gate (>= 80 % where policy <= 30 %) | generations "
        "x popsize x K | stored (generation, select) | env steps | wall (s) | steps / s (wall, CPU) |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| {s['height']:.2f} | {s['policy_val_successes']}/{s['val_trials']} | {s['residual_val_successes']}/"
        f"{s['val_trials']} | {'pass' if s['gate_pass'] else 'fail'} | {s['settings']['generations']} x "
        f"{s['settings']['popsize']} x {s['settings']['k']} | {st['generation']}, {st['select_successes']}/"
        f"{st['select_trials']} | {s['env_steps']} | {s['wall_s']:.0f} | {s['steps_per_wall_s']:.0f}, "
        f"{s['steps_per_cpu_s']:.0f} |", ""])


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    from bench.cto import harvest as hv
    from bench.evaluate import load_run
    from bench.io import atomic_write_csv, atomic_write_json, atomic_write_text, ensure_writable_dir
    from bench.provenance import command_line, git_commit, now_iso, package_versions

    ap = argparse.ArgumentParser(prog="python -m bench.cto.residual", description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", type=Path, required=True, help="the finished run whose policy the residual is added to")
    ap.add_argument("--harvest", type=Path, required=True, help="its harvest (python -m bench.cto.harvest --run RUN)")
    ap.add_argument("--height", type=float, required=True, help="a block height of the harvest, m")
    ap.add_argument("--out", type=Path, required=True)
    d = GateConfig(0.0)
    for name in ("generations", "popsize", "k", "keyframes", "knot_steps", "select_every", "horizon", "seed"):
        ap.add_argument(f"--{name.replace('_', '-')}", type=int, default=getattr(d, name))
    ap.add_argument("--sigma0", type=float, default=d.sigma0)
    ap.add_argument("--channels", choices=("joints", "sagittal"), default=d.channels,
                    help="residual per joint (12) or CTO's 4 sagittal channels, both sides alike")
    ap.add_argument("--fixed-starts", action="store_true", help="the same K opt starts in every generation")
    a = ap.parse_args(argv)
    cfg = GateConfig(**{n: getattr(a, n) for n in ("height", "generations", "popsize", "k", "keyframes", "knot_steps",
                                                   "sigma0", "select_every", "horizon", "seed", "fixed_starts", "channels")})
    try:
        h = hv.load(a.harvest)
        h.stage_of(cfg.height)
        if not (a.run / "model.zip").is_file():
            raise UserError(f"'{a.run}' has no final model.zip; pass a finished run folder")
        if hashlib.sha256((a.run / "model.zip").read_bytes()).hexdigest() != h.manifest["model_sha256"]:
            raise UserError(f"harvest {a.harvest} was harvested from another model than {a.run}/model.zip; "
                            f"harvest this run")
        cfg.horizon = cfg.horizon or int(h.manifest["horizon"])
        n_opt = len(h.indices("opt"))
        if min(cfg.generations, cfg.keyframes, cfg.knot_steps, cfg.select_every, cfg.horizon) < 1 or cfg.popsize < 2 \
                or not (1 <= cfg.k <= n_opt) or not cfg.sigma0 > 0:
            raise UserError(f"--generations, --keyframes, --knot-steps, --select-every, --horizon must be >= 1, "
                            f"--popsize >= 2, --k in [1, {n_opt}] (the harvest's opt starts), --sigma0 > 0; got "
                            f"{cfg.generations}, {cfg.keyframes}, {cfg.knot_steps}, {cfg.select_every}, "
                            f"{cfg.horizon}, {cfg.popsize}, {cfg.k}, {cfg.sigma0}")
        ensure_writable_dir(a.out)
        try:
            run = load_run(a.run)
        except ValueError as exc:
            raise UserError(f"run '{a.run}' cannot be loaded: {exc}") from None
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(1)
    s = optimise(run, h, cfg)
    hist = s.pop("history")
    s.update(run=a.run.as_posix(), harvest=a.harvest.as_posix(), harvest_npz_sha256=h.manifest["npz_sha256"],
             versions=package_versions(), git_commit=git_commit(), measured=now_iso(), command=command_line())
    atomic_write_csv(a.out / "history.csv", pd.DataFrame(hist))
    atomic_write_json(a.out / "summary.json", s)
    atomic_write_text(a.out / "table.md", table(s))
    print(table(s))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
