"""Orchestration of ``bench cto``: curricular run, vanilla run, buffers, manifests, tables.

Run folder ``<out>`` (default ``bench.io.output_root()/cto/<task>``)::

  curricular/  settings.json, stages/stage_KK.npz (checkpoints), buffer.npz + buffer.json,
               history.csv (one row per CMA-ES generation), manifest.json
  vanilla/     the same for the hardest height alone (one stage)
  comparison.csv, comparison.md, curves.png       (bench.cto.report)
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from bench.cto.optimize import (ENV_KWARGS, RESET_SEED, CTOConfig, Evaluator, StageResult, make_env,
                                run_curriculum, run_vanilla)
from bench.cto.trajectory import SUCCESS_BONUS, TERMINATION_PENALTY

OBJECTIVE_TEXT = (f"minimise -(return + {SUCCESS_BONUS:g} * success - {TERMINATION_PENALTY:g} * "
                  f"terminated_before_success); return = sum of the env's task reward")


def build_buffer(cfg: CTOConfig, results: list[StageResult], path_npz: Path) -> dict:
    """Roll out each stage's best keyframes, replay them through env.step (observations and a
    bit-identity check), and write the buffer. Returns the buffer manifest."""
    from bench.cto.buffer import save_buffer
    from envs.laikago import replay_actions

    par = cfg.par
    T = par.horizon_steps
    M = len(results)
    nan = np.nan
    A = {"qpos": np.full((M, T + 1, 19), nan), "qvel": np.full((M, T + 1, 18), nan),
         "obs": np.full((M, T + 1, 55), nan), "actions": np.full((M, T, 12), nan),
         "rewards": np.full((M, T), nan), "params": np.stack([r.best_params for r in results]),
         "height": np.array([r.height for r in results]), "x": np.full(M, float(cfg.x)),
         "objective": np.zeros(M), "returns": np.zeros(M), "length": np.zeros(M, np.int64),
         "first_success_step": np.full(M, -1, np.int64), "is_success": np.zeros(M, bool)}
    stages = []
    env = make_env(cfg.task, cfg.env_version)
    base = env.unwrapped
    for k, r in enumerate(results):
        ev = Evaluator(cfg.task, r.height, cfg.x, par, 1, cfg.env_version)
        start = None
        if cfg.starts:  # running starts (bench.cto.running): the stage's nominal harvested state
            from bench.cto.running import nominal_start

            from bench.cto.running import base_actions

            start = nominal_start(cfg, r.height)
            ev.ro.initial_state, ev.base = start[:2], base_actions(cfg, r.height)
        try:
            f, res = ev(r.best_params[None])
        finally:
            ev.close()
        L = int(res.length[0])
        acts = ev.actions(r.best_params)[:L]
        opts = {"height": float(r.height), "x": float(cfg.x)}
        obs0, _ = env.reset(seed=RESET_SEED, options=opts)
        if start is not None:
            from bench.cto.harvest import restore

            obs0 = restore(env, start[0], start[1], start[2], r.height, cfg.x, start[3])
        obs, qpos, qvel, rew, succ_steps, upz = [obs0], [base.data.qpos.copy()], [base.data.qvel.copy()], [], [], []
        for t in range(L):
            o, rwd, term, trunc, info = env.step(acts[t])
            obs.append(o); qpos.append(base.data.qpos.copy()); qvel.append(base.data.qvel.copy())
            rew.append(rwd); succ_steps.append(info["is_success"]); upz.append(info["up_z"])
            if term or trunc:
                break
        qpos = np.array(qpos)
        if qpos.shape != res.qpos[0, : L + 1].shape or not np.array_equal(qpos, res.qpos[0, : L + 1]):
            raise RuntimeError(f"stage {k}: env.step replay differs from the rollout (bit identity broken)")
        if start is None:
            chk = replay_actions(env, acts, seed=RESET_SEED, options=opts)
            assert chk["is_success"] == bool(res.is_success[0])
        A["qpos"][k, : L + 1] = qpos
        A["qvel"][k, : L + 1] = np.array(qvel)
        A["obs"][k, : L + 1] = np.array(obs)
        A["actions"][k, :L] = acts
        A["rewards"][k, :L] = np.array(rew)
        A["objective"][k] = float(f[0])
        A["returns"][k] = float(res.returns[0])
        A["length"][k] = L
        A["is_success"][k] = bool(res.is_success[0])
        fs = int(np.argmax(succ_steps)) if any(succ_steps) else -1
        A["first_success_step"][k] = fs
        stages.append({"stage": k, "height": float(r.height), "x": float(cfg.x), "reset_options": opts,
                       "objective": float(f[0]), "return": float(res.returns[0]),
                       "is_success": bool(res.is_success[0]), "length": L, "first_success_step": fs,
                       "first_success_time_s": None if fs < 0 else round((fs + 1) * base.dt, 3),
                       "min_up_z": float(np.min(upz)), "max_trunk_z": float(qpos[:, 2].max()),
                       "min_up_z_until_success": float(np.min(upz[: fs + 1])) if fs >= 0 else None,
                       "terminated": bool(res.terminated[0].any())})
    env.close()
    man = {"task": cfg.task, "env_id": cfg.env_id, "env_kwargs": dict(ENV_KWARGS),
           "reset_seed": RESET_SEED, "dt": 0.03, "stages": stages, "parametrisation": par.to_dict(),
           "objective": OBJECTIVE_TEXT}
    if cfg.robust:
        from bench.cto.robust import add_robustness
        from bench.cto.running import add_harvest_robustness

        man["objective"] = ROBUST_OBJECTIVE_TEXT
        (add_harvest_robustness if cfg.starts else add_robustness)(cfg, results, man, A)
    save_buffer(path_npz, man, A)
    return man


ROBUST_OBJECTIVE_TEXT = ("minimise the mean over the stage's K perturbed starts of -(return + "
                         f"{SUCCESS_BONUS:g} * success - {TERMINATION_PENALTY:g} * terminated); return = sum "
                         "of the env's task reward; the stored actions are the best mean's, from the nominal start")


def history_frame(results: list[StageResult]):
    import pandas as pd

    return pd.DataFrame([row for r in results for row in r.history])


def write_run(cfg: CTOConfig, out: Path, mode: str, results: list[StageResult], started: str, wall_s: float,
              extra: dict | None = None) -> dict:
    from bench.io import atomic_write_csv, atomic_write_json
    from bench.provenance import command_line, git_commit, host_info, now_iso, package_versions

    man_buf = build_buffer(cfg, results, out / "buffer.npz")
    atomic_write_csv(out / "history.csv", history_frame(results))
    evals = int(sum(r.evaluations for r in results))
    solved = [s["height"] for s in man_buf["stages"] if s["is_success"]]
    manifest = {"schema": 1, "kind": f"cto-{mode}", "task": cfg.task, "env_id": cfg.env_id,
                "mode": mode, "settings": {**cfg.settings(), "workers": cfg.workers},
                "heights": [r.height for r in results], "seed": cfg.seed, "objective": man_buf["objective"],
                "parametrisation": cfg.par.to_dict(), "evaluations": evals,
                "stages": [r.summary() for r in results],
                "stages_solved": len(solved), "highest_height_solved": max(solved) if solved else None,
                "hardest_solved": bool(man_buf["stages"][-1]["is_success"]),
                "versions": package_versions(), "git_commit": git_commit(), "host": host_info(),
                "started": started, "finished": now_iso(), "wall_time_s": round(wall_s, 1),
                "optimisation_wall_s": round(sum(r.wall_s for r in results), 1),
                "evaluations_per_s": round(evals / max(1e-9, sum(r.wall_s for r in results)), 2),
                "command": command_line(), **(extra or {})}
    atomic_write_json(out / "manifest.json", manifest)
    return manifest


def run_task(cfg: CTOConfig, out: Path, vanilla: bool = True, log: Callable[[str], None] = print) -> dict:
    """Curricular run (+ vanilla baseline with the same number of evaluations) into ``out``."""
    from bench.provenance import now_iso

    from bench.io import ensure_writable_dir

    cfg.validate()
    out = Path(out)
    ensure_writable_dir(out)  # a one-line error before anything is written
    t0, started = time.time(), now_iso()
    log(f"CTO {cfg.task}: heights {cfg.heights()} popsize {cfg.popsize} <= {cfg.iterations} iterations/stage, "
        f"dim {cfg.par.dim}, workers {cfg.workers}, out {out}")
    cur = run_curriculum(cfg, out / "curricular", log=log)
    m_cur = write_run(cfg, out / "curricular", "curricular", cur, started, time.time() - t0)
    log(f"curricular: {m_cur['stages_solved']}/{cfg.stages} stages solved, highest {m_cur['highest_height_solved']}, "
        f"{m_cur['evaluations']} evaluations")
    out_m = {"curricular": m_cur}
    if vanilla:
        t1, started1 = time.time(), now_iso()
        van = run_vanilla(cfg, out / "vanilla", m_cur["evaluations"], log=log)
        m_van = write_run(cfg, out / "vanilla", "vanilla", [van], started1, time.time() - t1,
                          {"budget_evaluations": m_cur["evaluations"]})
        out_m["vanilla"] = m_van
        from bench.cto.report import write_comparison

        write_comparison(out, log=log)
    return out_m
