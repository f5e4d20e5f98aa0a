"""Evaluation rate of ``bench cto`` vs raw ``mujoco.rollout`` on the same model.

Both sides simulate the same population (``popsize`` keyframe vectors drawn
around standing with sigma0, the horizon of the config) with the same number of
threads (``workers``), on the block model of the hardest height:

* raw: ``mujoco.rollout.Rollout(nthread=W).rollout(models, datas, state0, control)`` with
  the control already expanded to physics steps (physics only, nothing else);
* bench cto: one full CMA-ES evaluation as the optimiser does it (keyframes -> actions,
  ``OpenLoopRollout.run`` = the same rollout + rewards/termination/success via
  ``step_terms``, objective).

The two are timed alternately ``repeats`` times; the median of each is reported.
"""

from __future__ import annotations

import time

import numpy as np


def measure_rate(cfg, repeats: int = 7) -> dict:
    import mujoco
    import mujoco.rollout

    from bench.cto.optimize import Evaluator
    from bench.provenance import host_info, now_iso, package_versions
    from bench.cto.trajectory import knots_to_actions
    from envs.laikago import ACTION_SCALE, STAND_POSE

    h = cfg.heights()[-1]
    ev = Evaluator(cfg.task, h, cfg.x, cfg.par, cfg.workers, cfg.env_version)
    rng = np.random.default_rng(cfg.seed)
    xs = cfg.sigma0 * rng.standard_normal((cfg.popsize, cfg.par.dim))
    model = ev.ro._model_for(ev.task)
    state0, warm0 = ev.ro.initial_state
    k = ev.ro.frame_skip
    ctrl = np.repeat(STAND_POSE + ACTION_SCALE * knots_to_actions(xs, cfg.par), k, axis=1)
    B = len(xs)
    models = [model] * B
    datas = [mujoco.MjData(model) for _ in range(cfg.workers)]
    init = np.tile(state0, (B, 1))
    warm = np.tile(warm0, (B, 1))
    pool = mujoco.rollout.Rollout(nthread=cfg.workers)

    def raw():
        pool.rollout(models, datas, init, ctrl, initial_warmstart=warm)

    def ours():
        ev(xs)

    raw(); ours()  # warm up
    t_raw, t_ours = [], []
    for _ in range(repeats):
        t0 = time.perf_counter(); raw(); t_raw.append(time.perf_counter() - t0)
        t0 = time.perf_counter(); ours(); t_ours.append(time.perf_counter() - t0)
    pool.close()
    ev.close()
    r_raw = B / float(np.median(t_raw))
    r_ours = B / float(np.median(t_ours))
    return {"task": cfg.task, "height": h, "popsize": B, "workers": cfg.workers,
            "horizon_steps": cfg.par.horizon_steps, "physics_steps_per_eval": cfg.par.horizon_steps * k,
            "repeats": repeats, "raw_rollout_evals_per_s": round(r_raw, 2),
            "bench_cto_evals_per_s": round(r_ours, 2), "ratio": round(r_ours / r_raw, 3),
            "raw_physics_steps_per_s": round(r_raw * cfg.par.horizon_steps * k),
            "measured": now_iso(), "host": host_info(), "versions": package_versions()}
