"""CMA-ES over a curriculum of block heights (paper 000's CTO), and the vanilla baseline.

Curricular run: M stages at heights ``linspace(0, max_height, M)`` (0.05 m apart
for the defaults M = 9, 0.4 m). Stage 0 starts CMA-ES at the standing pose
(all-zero keyframes) with ``sigma0``; stage k > 0 starts at the **best solution
of stage k-1** with ``sigma_warm``.

Step size. ``sigma0 = 0.4`` (in action units, 1 = the full half-range of a
joint: 0.4 is 0.48 rad of hip, 0.4 rad of knee) is the setting of the
feasibility search that solved every height; from standing, a jump has to be
found, which needs a wide search. ``sigma_warm = 0.25``: a 0.05 m raise of the
block changes the needed motion a little (the previous solution often clears
the next height with small changes to the take-off), so the search should stay
near the warm start and not forget it — at 0.4 a third of the population moves
some knot by more than 1 unit and lands on clipped, unrelated motions — while
it must stay wide enough to escape the neighbourhood if the old jump is too low
(open-loop jumps are chaotic: 1e-3 changes already alter the outcome, so 0.25 is
still a broad search in outcome space). CMA-ES adapts sigma from there.

Stage stop: after ``iterations`` generations, or ``extra_iterations``
generations after the stage's first success (to polish the objective), so
that easy stages do not eat the budget. The vanilla baseline runs CMA-ES on
the hardest height alone, from the standing pose with ``sigma0``, for the same
total number of evaluations as the curricular run used, with no early stop.

Determinism: CMA-ES seeded with ``seed + k`` at stage k (vanilla:
``seed + 1000``); rollouts are bit-identical for any number of threads, so a run
is the same whatever ``workers`` is. Each finished stage is checkpointed
(``stages/stage_KK.npz``, atomic); a rerun with the same settings resumes
after the last finished stage. Within a stage the optimiser state is also pickled every 10
generations (``stages/stage_KK.partial.pkl``, removed when the stage ends), so a killed
vanilla run (one long stage) loses at most 10 generations; a resumed run gives the same
result as an uninterrupted one.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from bench.cto.checkpoint import (StageResult, _partial_path, _stage_path, check_resume, load_stage,  # noqa: F401
                                  save_stage)
from bench.cto.evaluator import (ENV_IDS, ENV_KWARGS, ENV_VERSIONS, RESET_SEED, TASK_HEIGHT_RANGE,  # noqa: F401
                                 Evaluator, env_id_for, make_env)
from bench.cto.trajectory import Parametrisation
from bench.errors import UserError



@dataclass
class CTOConfig:
    task: str = "hurdle"
    stages: int = 9
    max_height: float = 0.4
    x: float = 0.0
    iterations: int = 100  # max CMA-ES generations per stage
    extra_iterations: int = 15  # generations after a stage's first success
    popsize: int = 24
    sigma0: float = 0.4
    sigma_warm: float = 0.25
    horizon_steps: int = 120
    knot_steps: int = 5
    seed: int = 0
    workers: int = 2
    # CTO v2 (issue 28): robust objective over K perturbed starts (0 = the v0 nominal objective)
    env_version: str = "v0"
    gait: str = "symmetric"
    perturbations: int = 0
    joint_noise: float = 0.02
    speed_noise: float = 0.3
    target: float = 0.8
    val_trials: int = 32
    select_trials: int = 24
    init: str | None = None  # a buffer whose stage-k keyframes start stage k (sigma_warm), e.g. v0's
    starts: str | None = None  # a harvest folder (bench.cto.harvest): running starts instead of perturbed standing
    start_base: str = "fit"  # with starts: "fit" (keyframes fitted to the policy's actions) or "policy" (added to them)

    @property
    def par(self) -> Parametrisation:
        return Parametrisation(self.horizon_steps, self.knot_steps, self.gait)

    @property
    def env_id(self) -> str:
        return env_id_for(self.task, self.env_version)

    @property
    def robust(self) -> bool:
        return self.perturbations > 0

    def heights(self) -> list[float]:
        from bench.cto.harvest import stage_heights

        return stage_heights(self.stages, self.max_height)

    def validate(self) -> None:
        from bench.cto.trajectory import GAITS

        if self.task not in ENV_IDS:
            raise UserError(f"task must be one of {sorted(ENV_IDS)}, got '{self.task}'", settings=["task"])
        if self.env_version not in ENV_VERSIONS:
            raise UserError(f"env_version must be one of {', '.join(ENV_VERSIONS)}, got '{self.env_version}'",
                            settings=["env_version"])
        if self.gait not in GAITS:
            raise UserError(f"gait must be one of {', '.join(GAITS)}, got '{self.gait}'", settings=["gait"])
        if self.perturbations < 0 or self.val_trials < 1 or self.select_trials < 1:
            raise UserError(f"perturbations must be >= 0, val_trials and select_trials >= 1, got "
                            f"{self.perturbations}, {self.val_trials} and {self.select_trials}",
                            settings=["perturbations", "val_trials", "select_trials"])
        for name in ("joint_noise", "speed_noise"):
            if not (0 <= getattr(self, name) < float("inf")):
                raise UserError(f"{name} must be a finite number >= 0, got {getattr(self, name)}", settings=[name])
        if self.start_base not in ("fit", "policy") or (self.start_base == "policy" and not self.starts):
            raise UserError(f"start_base must be fit or policy, and policy needs starts; got '{self.start_base}'",
                            settings=["start_base", "starts"])
        if self.starts is not None and self.perturbations < 1:
            raise UserError("starts needs perturbations K >= 1 (each generation's K harvested start states)",
                            settings=["starts", "perturbations"])
        if not (0 < self.target <= 1):
            raise UserError(f"target must be in (0, 1] (a success rate), got {self.target}", settings=["target"])
        if self.stages < 1:
            raise UserError(f"stages must be >= 1, got {self.stages}", settings=["stages"])
        lo, hi = TASK_HEIGHT_RANGE
        if not (lo < self.max_height <= hi):
            raise UserError(f"max_height must be in ({lo}, {hi}] m (the env's block height range), "
                            f"got {self.max_height}", settings=["max_height"])
        if not (0.0 <= self.x <= 10.0):
            raise UserError(f"x must be in [0, 10] m (the env's block position range), got {self.x}", settings=["x"])
        for name in ("iterations", "popsize", "workers", "horizon_steps", "knot_steps"):
            if getattr(self, name) < 1:
                raise UserError(f"{name} must be >= 1, got {getattr(self, name)}", settings=[name])
        if self.popsize < 2:
            raise UserError(f"popsize must be >= 2 (CMA-ES needs a population), got {self.popsize}",
                            settings=["popsize"])
        if self.extra_iterations < 0:
            raise UserError(f"extra_iterations must be >= 0, got {self.extra_iterations}",
                            settings=["extra_iterations"])
        for name in ("sigma0", "sigma_warm"):
            v = getattr(self, name)
            if not (0 < v < float("inf")):  # also rejects nan
                raise UserError(f"{name} must be a finite number > 0, got {v}", settings=[name])

    def settings(self) -> dict:
        """What must match for a resume (workers may differ: results do not depend on it).
        The v2 fields appear only when they differ from v0's behaviour, so v0 run folders resume; the
        running-start fields only when set, so robust (v2) run folders written before them resume."""
        d = asdict(self)
        d.pop("workers")
        v0 = CTOConfig()
        for k in ("env_version", "gait", "perturbations", "joint_noise", "speed_noise", "target", "val_trials",
                  "select_trials", "init", "starts", "start_base"):
            if (not self.robust or k in ("starts", "start_base")) and d[k] == getattr(v0, k):
                d.pop(k)
        return d


def run_stage(ev: Evaluator, mean: np.ndarray, sigma: float, cfg: CTOConfig, stage: int, seed: int,
              max_evaluations: int | None = None, early_stop: bool = True,
              log: Callable[[str], None] = print, evals_before: int = 0, label: str = "",
              partial: Path | None = None, partial_every: int = 10) -> StageResult:
    """CMA-ES at one height; returns the best solution seen (lowest objective).

    With ``partial``, the optimiser state (CMA-ES object with its random state, best so far,
    history) is pickled there atomically every ``partial_every`` generations, and a run that
    finds the file continues from it: the result equals that of an uninterrupted run.
    """
    import pickle

    from cmaes import CMA

    t0 = time.time()
    opt = CMA(mean=np.asarray(mean, dtype=np.float64).copy(), sigma=float(sigma),
              population_size=cfg.popsize, seed=seed)
    best_f, best_x, best_s = np.inf, np.asarray(mean, dtype=np.float64).copy(), False
    first_succ = None
    history = []
    it = 0
    evals = 0
    start = 0
    wall_before = 0.0
    if partial is not None and Path(partial).exists():
        with open(partial, "rb") as fh:
            st = pickle.load(fh)
        opt, best_f, best_x, best_s = st["opt"], st["best_f"], st["best_x"], st["best_s"]
        # cmaes pickles neither its RandomState nor C as is (it stores a symmetrised triangle):
        # restore both exactly so the resumed run equals an uninterrupted one
        opt._rng.set_state(st["rng"])
        opt._C = st["C"]
        first_succ, history, evals, start, wall_before = (st["first_succ"], st["history"], st["evals"],
                                                          st["next_it"], st["wall_s"])
        log(f"{label}stage {stage}: resumed mid-stage at iteration {start} ({evals} evaluations done)")
    max_iters = cfg.iterations if max_evaluations is None else int(np.ceil(max_evaluations / cfg.popsize))
    select = getattr(ev, "select", None)  # robust: the stored solution is picked on fixed starts
    if select is not None and start == 0:
        # the warm start itself is a candidate: a second pass from a robust buffer cannot end worse
        f0, r0 = ev(best_x[None])
        evals += 1
        best_f, sel0 = select(best_x, float(f0[0]), r0, 0)
        best_s = sel0 is not None and sel0 >= cfg.target - 1e-12
    for it in range(start, max_iters):
        if hasattr(ev, "set_generation"):
            ev.set_generation(it)
        xs = np.array([opt.ask() for _ in range(opt.population_size)])
        f, res = ev(xs)
        evals += len(xs)
        opt.tell(list(zip(xs, f)))
        i = int(np.argmin(f))
        score, sel = (float(f[i]), None) if select is None else select(xs[i], float(f[i]), res, i)
        if score < best_f:
            best_f, best_x = score, xs[i].copy()
            best_s = bool(res.is_success[i]) if select is None else (sel is not None and sel >= cfg.target - 1e-12)
        n_succ = int(res.is_success.sum())
        rate = getattr(res, "success_rate", None)  # robust evaluations: success rate over the K starts
        if (best_s if select is not None else n_succ) and first_succ is None:
            first_succ = it
        history.append({"stage": stage, "height": ev.task.height, "iteration": it,
                        "evaluations": evals_before + evals, "gen_best": float(f[i]),
                        "gen_median": float(np.median(f)), "best_so_far": best_f,
                        "best_success": best_s, "gen_successes": n_succ, "sigma": float(opt._sigma),
                        **({} if rate is None else {"gen_best_rate": float(rate[i]),
                                                    "gen_max_rate": float(rate.max()),
                                                    "gen_best_select_rate": sel})})
        if it % 10 == 0 or it == max_iters - 1:
            log(f"{label}stage {stage} h {ev.task.height:.2f} it {it:4d} evals {evals_before + evals:6d} "
                f"best {best_f:8.2f} succ {int(best_s)} gen-succ {n_succ:2d}/{len(xs)} "
                f"{'' if rate is None else 'max-rate %.2f sel %s ' % (rate.max(), sel)}sigma {opt._sigma:.3f} "
                f"t {time.time() - t0:5.0f}s")
        if early_stop and first_succ is not None and it - first_succ >= cfg.extra_iterations:
            break
        if partial is not None and (it + 1) % partial_every == 0:
            from bench.io import atomic_path

            blob = pickle.dumps({"opt": opt, "rng": opt._rng.get_state(), "C": opt._C.copy(), "best_f": best_f, "best_x": best_x, "best_s": best_s,
                                 "first_succ": first_succ, "history": history, "evals": evals,
                                 "next_it": it + 1, "wall_s": wall_before + time.time() - t0})
            with atomic_path(partial) as tmp:
                tmp.write_bytes(blob)
    return StageResult(stage, float(ev.task.height), best_x, best_f, best_s, first_succ, it + 1, evals,
                       round(wall_before + time.time() - t0, 2), float(opt._sigma), history)


def make_evaluator(cfg: CTOConfig, k: int, h: float) -> Evaluator:
    """Stage k's evaluator: nominal (v0) or robust over the stage's K perturbed starts (v2)."""
    if not cfg.robust:
        return Evaluator(cfg.task, h, cfg.x, cfg.par, cfg.workers, cfg.env_version)
    if cfg.starts:
        from bench.cto.running import HarvestEvaluator

        return HarvestEvaluator(cfg, k, h)
    from bench.cto.robust import RobustEvaluator, stage_perturbations

    return RobustEvaluator(cfg.task, h, cfg.x, cfg.par, cfg.workers,
                           lambda g: stage_perturbations(cfg, k, "opt", g), cfg.target,
                           version=cfg.env_version, select=stage_perturbations(cfg, k, "select"))


# ------------------------------------------------------------------ runs
def run_curriculum(cfg: CTOConfig, out: Path, log: Callable[[str], None] = print) -> list[StageResult]:
    """Curricular CTO: stages 0..M-1, each warm-started from the previous best."""
    cfg.validate()
    out = Path(out)
    check_resume(out, "curricular", cfg)
    results: list[StageResult] = []
    mean = np.zeros(cfg.par.dim)
    sigma = cfg.sigma0
    evals = 0
    inits = initial_means(cfg) if cfg.init else None
    for k, h in enumerate(cfg.heights()):
        if inits is not None:
            mean, sigma = inits[k], cfg.sigma_warm
        elif cfg.starts and k == 0:  # running starts: stage 0 from the policy's own actions
            from bench.cto.running import fitted_mean

            mean = fitted_mean(cfg, k, h) if cfg.start_base == "fit" else np.zeros(cfg.par.dim)
        r = load_stage(out, k)
        if r is not None:
            log(f"stage {k} h {h:.2f}: resumed from checkpoint (best {r.best_objective:.2f}, "
                f"success {r.is_success})")
        else:
            ev = make_evaluator(cfg, k, h)
            try:
                r = run_stage(ev, mean, sigma, cfg, k, cfg.seed + k, log=log, evals_before=evals,
                              partial=_partial_path(out, k))
            finally:
                ev.close()
            save_stage(out, r)
            _partial_path(out, k).unlink(missing_ok=True)
            log(f"== stage {k} h {h:.2f} done: best {r.best_objective:.2f} success {r.is_success} "
                f"iterations {r.iterations} evals {r.evaluations} wall {r.wall_s:.0f}s")
        results.append(r)
        evals += r.evaluations
        mean, sigma = r.best_params, cfg.sigma_warm
    return results


def initial_means(cfg: CTOConfig) -> list[np.ndarray]:
    """Stage k's start from the ``cfg.init`` buffer's stage at the same height: its keyframes cut or
    padded (last knot repeated) to this horizon; for ``gait="phase"`` the init buffer's phase (0, i.e.
    symmetric, from a symmetric buffer)."""
    from bench.cto.buffer import load_buffer
    from bench.cto.trajectory import CHANNELS

    buf = load_buffer(cfg.init, task=cfg.task)
    par0 = buf.manifest["parametrisation"]
    out = []
    for h in cfg.heights():
        k = int(np.argmin(np.abs(buf.heights - h)))
        if abs(buf.heights[k] - h) > 1e-9 or par0["knot_steps"] != cfg.knot_steps:
            raise UserError(f"init {cfg.init} has no stage at height {h:g} m with knot spacing "
                            f"{cfg.knot_steps}; pass a buffer with the same stages, max_height and knot_steps",
                            settings=["init", "stages", "max_height", "knot_steps"])
        kn = buf.arrays["params"][k][: par0["n_knots"] * CHANNELS].reshape(-1, CHANNELS)
        n = cfg.par.n_knots
        kn = np.concatenate([kn, np.repeat(kn[-1:], max(0, n - len(kn)), 0)])[:n]
        phase = float(buf.arrays["params"][k][-1]) if par0.get("gait") == "phase" else 0.0
        out.append(np.append(kn.ravel(), phase) if cfg.gait == "phase" else kn.ravel())
    return out


def run_vanilla(cfg: CTOConfig, out: Path, total_evaluations: int,
                log: Callable[[str], None] = print) -> StageResult:
    """Vanilla CMA-ES on the hardest height only, from standing, for ``total_evaluations``."""
    cfg.validate()
    out = Path(out)
    check_resume(out, "vanilla", cfg, {"total_evaluations": int(total_evaluations)})
    r = load_stage(out, 0)
    if r is not None:
        log(f"vanilla: resumed from checkpoint (best {r.best_objective:.2f}, success {r.is_success})")
        return r
    h = cfg.heights()[-1]
    ev = make_evaluator(cfg, 0, h)
    try:
        r = run_stage(ev, np.zeros(cfg.par.dim), cfg.sigma0, cfg, 0, cfg.seed + 1000,
                      max_evaluations=total_evaluations, early_stop=False, log=log, label="vanilla ",
                      partial=_partial_path(out, 0))
    finally:
        ev.close()
    save_stage(out, r)
    _partial_path(out, 0).unlink(missing_ok=True)
    log(f"== vanilla h {h:.2f} done: best {r.best_objective:.2f} success {r.is_success} evals {r.evaluations}")
    return r
