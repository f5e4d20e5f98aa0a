"""Running approach states harvested from a trained policy, as CTO start states (issue 28, step 2).

CTO v2's references start standing 0.3 m before the block; the RL policy arrives running at
2.6-3.1 m/s. This module rolls out a trained run's policy (its final model and VecNormalize,
loaded as ``bench evaluate`` loads them, deterministic actions) on the run's env with the block
far away (``x_far``, default 3 m: near face at 3.5 m) at a given height, from the env's training
reset noise (0.02 rad) and distinct reset seeds, and records the **full physics state**
(``mjSTATE_FULLPHYSICS``, the solver warm start and the env's previous action, i.e. everything
``env.step`` and :class:`envs.laikago.OpenLoopRollout` read) at the first control step where the
trunk is at most ``d`` m before the block's near face (default 1.0 m: the policy's forward speed
is steady from ~1.5 m on, measured std 0.12-0.19 m/s over 0.5-1.5 m). The state is translated
along x into CTO's block frame (near face at ``BLOCK_GAP + cto_x`` = 0.5 m), so the block is at
the same distance ahead. From each state the policy's own next ``horizon`` actions (closed loop,
in the harvest frame) are stored too, with their outcome.

Per stage height the states are split by reset seed into disjoint sets: one **nominal** start
(whose trajectory a buffer stores: the first of 50 episodes whose closed-loop continuation
succeeds and stays up, so stage 0's fit starts from a jump the policy made), ``opt`` (CMA-ES
draws its K starts per generation from it),
``select`` (fixed: picks the stored solution) and ``val`` (seen by nothing in the optimisation).
Episodes that end before reaching ``d`` are skipped (counted in the manifest).

Files ``harvest.npz`` (arrays with a leading stage axis) and ``harvest.json`` (settings, sets,
sha256 of the npz, the run's model sha256). Hand-written: no library harvests MuJoCo states from
an SB3 policy.

    python -m bench.cto.harvest --run RUN --task jump_up --heights 0.25 --out DIR
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from bench.errors import UserError, parser_flags
from envs.laikago import BLOCK_GAP

FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
SETS = ("nominal", "opt", "select", "val")
NOMINAL_TRIES = 50
MAX_STARTS = 240  # opt + select + val per height: up to 20 episodes each, seeds below the nominal's (+5000)
ARRAYS = ("state", "warmstart", "prev_action", "sensordata", "obs", "policy_actions", "policy_length", "policy_success",
          "policy_terminated", "distance", "speed", "reset_seed", "step")


@dataclass
class Harvest:
    """Harvested starts: ``arrays[name][stage, i]``; ``sets[name]`` = index slice of each set."""

    manifest: dict
    arrays: dict

    @property
    def heights(self) -> np.ndarray:
        return np.asarray(self.manifest["heights"], dtype=float)

    def indices(self, which: str) -> np.ndarray:
        a, b = self.manifest["sets"][which]
        return np.arange(a, b)

    def stage_of(self, height: float) -> int:
        k = int(np.argmin(np.abs(self.heights - height)))
        if abs(self.heights[k] - height) > 1e-9:
            raise UserError(f"harvest {self.manifest.get('path', '')} has no starts at height {height:g} m "
                            f"(it has {', '.join(f'{h:g}' for h in self.heights)}); harvest that height")
        return k

    def start(self, k: int, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(state, warmstart) of start i of stage k, for ``OpenLoopRollout.run(initial_state=...)``."""
        return self.arrays["state"][k, i].copy(), self.arrays["warmstart"][k, i].copy()

    def starts(self, k: int, which: str) -> list:
        return [self.start(k, i) for i in self.indices(which)]


def restore(env, state: np.ndarray, warmstart: np.ndarray, prev_action: np.ndarray, height: float, x: float,
            sensordata: np.ndarray | None = None):
    """Put a freshly reset env (block at ``height``, ``x``) into a harvested state; returns the obs.

    ``env.step`` from here continues the harvested trajectory (bit for bit in the harvest frame).
    ``sensordata``: the harvested step's sensor values (the env's contact flags come from the last
    physics substep, not from the state itself), so the returned obs is the harvested one."""
    base = env.unwrapped
    env.reset(seed=0, options={"height": float(height), "x": float(x)})
    mujoco.mj_setState(base.model, base.data, np.asarray(state, dtype=np.float64), FULL)
    base.data.qacc_warmstart[:] = warmstart
    mujoco.mj_forward(base.model, base.data)  # sensors (contact flags) for the observation
    if sensordata is not None:
        base.data.sensordata[:] = sensordata
    base._prev_action = np.asarray(prev_action, dtype=np.float64).copy()
    return base._get_obs()


def shift_state(state: np.ndarray, dx: float) -> np.ndarray:
    """The physics state moved by ``dx`` along world x (state[0] is time, state[1] qpos[0])."""
    s = np.asarray(state, dtype=np.float64).copy()
    s[1] += dx
    return s


def harvest_one(run, env, height: float, seed: int, d: float, x_far: float, horizon: int,
                cto_x: float = 0.0, max_steps: int = 600) -> dict | None:
    """One episode: the state at distance <= d before the block (CTO frame) and the policy's next
    ``horizon`` actions; None if the episode ends first."""
    base = env.unwrapped
    obs, _ = env.reset(seed=int(seed), options={"height": float(height), "x": float(x_far)})
    near = float(base.current_task.near)
    for t in range(max_steps):
        if near - float(base.data.qpos[0]) <= d:
            break
        action, _ = run.model.predict(run.normalize(obs), deterministic=True)
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            return None
    else:
        return None
    state, warm = base.get_physics_state()
    rec = {"state": shift_state(state, (BLOCK_GAP + cto_x) - near), "warmstart": warm,
           "prev_action": base._prev_action.copy(), "sensordata": base.data.sensordata.copy(), "obs": obs.copy(),
           "distance": near - float(base.data.qpos[0]), "speed": float(base.data.qvel[0]), "reset_seed": int(seed),
           "step": t}
    acts = np.zeros((horizon, 12))
    length, succ, term = 0, False, False
    for j in range(horizon):
        a, _ = run.model.predict(run.normalize(obs), deterministic=True)
        acts[j] = np.clip(a, -1.0, 1.0)
        obs, _, term, trunc, info = env.step(a)
        length, succ = j + 1, bool(info["is_success"])
        if term or trunc:
            break
    return {**rec, "policy_actions": acts, "policy_length": length, "policy_success": succ,
            "policy_terminated": bool(term)}


def pick_nominal(run, env, height, seed0: int, d, x_far, horizon, cto_x, tries: int = NOMINAL_TRIES) -> dict:
    """The nominal start: the first of ``tries`` episodes (seeds ``seed0 + j``) whose closed-loop
    continuation succeeds, else the first that reaches ``d`` (its actions seed stage 0's fit)."""
    first = None
    for j in range(tries):
        r = harvest_one(run, env, height, seed0 + j, d, x_far, horizon, cto_x)
        if r is not None and r["policy_success"] and not r["policy_terminated"]:
            return r
        first = first or r
    if first is None:
        raise UserError(f"the policy never reached {d:g} m before the block in {tries} episodes at {height:g} m")
    return first


def counts_of(n_opt: int, n_select: int, n_val: int) -> dict:
    """The index ranges of the sets in each stage's arrays: nominal 0, then opt, select, val."""
    out, i = {}, 0
    for name, n in zip(SETS, (1, n_opt, n_select, n_val)):
        out[name] = [i, i + n]
        i += n
    return out


def harvest(run, heights, n_opt: int, n_select: int, n_val: int, d: float = 1.0, x_far: float = 3.0,
            horizon: int = 60, seed: int = 0, cto_x: float = 0.0, noise: float = 0.02,
            log=print) -> Harvest:
    """Harvest every set at every height; stage k's episodes use reset seeds ``seed * 10**6 + k * 10**4 + i``."""
    from bench.registry import get_algo, get_env

    entry = get_env(run.manifest["env"])
    env = get_algo(run.manifest["algo"]).wrap_env(entry.make(reset_noise_scale=noise),
                                                  run.manifest.get("hyperparams") or {}, entry, training=False)
    sets = counts_of(n_opt, n_select, n_val)
    N = sets["val"][1]
    per_stage, skipped = [], []
    try:
        for k, h in enumerate(heights):
            recs, i, skip = [pick_nominal(run, env, h, seed * 10**6 + k * 10**4 + 5000, d, x_far, horizon, cto_x)], 0, 0
            while len(recs) < N:
                if i >= 20 * N:
                    raise UserError(f"the policy of {run.run_dir} reached {d:g} m before the block in only "
                                    f"{len(recs)} of {i} episodes at height {h:g} m; pass a larger d or another run",
                                    settings=["d"])
                r = harvest_one(run, env, h, seed * 10**6 + k * 10**4 + i, d, x_far, horizon, cto_x)
                i += 1
                if r is None:
                    skip += 1
                else:
                    recs.append(r)
            per_stage.append({n: np.stack([np.asarray(r[n]) for r in recs]) for n in ARRAYS})
            skipped.append(skip)
            sp = per_stage[-1]["speed"]
            log(f"harvest h {h:.2f}: {N} starts ({skip} episodes ended before {d:g} m), speed "
                f"{sp.mean():.2f} +- {sp.std():.2f} m/s, policy closed-loop success "
                f"{per_stage[-1]['policy_success'].mean():.2f} within {horizon} steps")
    finally:
        env.close()
    arrays = {n: np.stack([s[n] for s in per_stage]) for n in ARRAYS}
    man = {"kind": "cto-harvest", "schema": 1, "env_id": run.manifest["env"], "task": env_task(run.manifest["env"]),
           "heights": [float(h) for h in heights], "d": float(d), "x_far": float(x_far), "cto_x": float(cto_x),
           "reset_noise": float(noise), "horizon": int(horizon), "seed": int(seed), "sets": sets,
           "skipped_episodes": skipped, "run_steps": int(getattr(run.model, "num_timesteps", 0)),
           "frame": f"harvested with the block near face at {BLOCK_GAP + x_far:g} m, stored translated by "
                    f"{cto_x - x_far:g} m along x (near face at {BLOCK_GAP + cto_x:g} m, CTO's frame)",
           "reset_seeds": "stage k, episode i of opt/select/val: seed * 10**6 + k * 10**4 + i (skipped episodes "
                          "consume a seed); nominal: the first of seed * 10**6 + k * 10**4 + 5000 + j, j < "
                          f"{NOMINAL_TRIES}, whose closed-loop continuation succeeds without falling, else the first",
           "policy": "deterministic actions of the run's final model on VecNormalize-normalised observations"}
    return Harvest(man, arrays)


def stage_heights(stages: int, max_height: float) -> list[float]:
    """The heights of ``bench cto --stages M --max-height H`` (as :meth:`CTOConfig.heights`)."""
    return [float(max_height)] if stages == 1 else [round(float(h), 6) for h in np.linspace(0.0, max_height, stages)]


def env_task(env_id: str) -> str:
    return {"LaikagoJumpUp": "jump_up", "LaikagoHurdle": "hurdle"}[env_id.split("-")[0]]


def save(h: Harvest, folder: Path, run_dir: Path) -> None:
    from bench.io import atomic_path, atomic_write_json
    from bench.provenance import command_line, git_commit, now_iso, package_versions

    bio = io.BytesIO()
    np.savez_compressed(bio, **h.arrays)
    data = bio.getvalue()
    with atomic_path(Path(folder) / "harvest.npz") as tmp:
        tmp.write_bytes(data)
    model = Path(run_dir) / "model.zip"
    atomic_write_json(Path(folder) / "harvest.json", {
        **h.manifest, "npz_sha256": hashlib.sha256(data).hexdigest(), "run": Path(run_dir).as_posix(),
        "model_sha256": hashlib.sha256(model.read_bytes()).hexdigest(), "versions": package_versions(),
        "git_commit": git_commit(), "written": now_iso(), "command": command_line()})


def load(path: Path | str) -> Harvest:
    """A harvest folder (or its harvest.npz); one-line UserError when missing or corrupt."""
    p = Path(path)
    folder = p if p.is_dir() else p.parent
    npz, js = folder / "harvest.npz", folder / "harvest.json"
    if not (npz.is_file() and js.is_file()):
        raise UserError(f"harvest '{path}' has no harvest.npz and harvest.json; write it with "
                        f"`python -m bench.cto.harvest --run RUN ... --out {path}`")
    man = json.loads(js.read_text())
    data = npz.read_bytes()
    if man.get("kind") != "cto-harvest" or hashlib.sha256(data).hexdigest() != man.get("npz_sha256"):
        raise UserError(f"harvest '{path}' is not a cto-harvest or its npz checksum differs; harvest it again")
    with np.load(io.BytesIO(data)) as z:
        arrays = {n: z[n] for n in ARRAYS}
    return Harvest({**man, "path": Path(path).as_posix()}, arrays)


def main(argv: list[str] | None = None) -> int:
    from bench.evaluate import load_run
    from bench.io import ensure_writable_dir

    ap = argparse.ArgumentParser(prog="python -m bench.cto.harvest", description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", type=Path, required=True, help="a finished run folder (<out>/<env>/<algo>/seed<k>)")
    ap.add_argument("--heights", type=float, nargs="+", default=None, help="block heights (default: the stages)")
    ap.add_argument("--stages", type=int, default=9, help="with --max-height: CTO's stage heights (default 9)")
    ap.add_argument("--max-height", type=float, default=0.4)
    ap.add_argument("--d", type=float, default=1.0, help="distance before the block's near face, m (default 1.0)")
    ap.add_argument("--x-far", type=float, default=3.0, help="block x while harvesting (default 3: near face 3.5 m)")
    ap.add_argument("--horizon", type=int, default=60, help="policy actions stored per start (default 60)")
    ap.add_argument("--opt", type=int, default=64, help="starts CMA-ES draws from (default 64)")
    ap.add_argument("--select", type=int, default=24, help="fixed selection starts (default 24)")
    ap.add_argument("--val", type=int, default=32, help="validation starts (default 32)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    try:
        if not (0.05 <= a.d <= a.x_far):
            raise UserError(f"--d must be in [0.05, {a.x_far:g}] m (the block is {BLOCK_GAP + a.x_far:g} m ahead), "
                            f"got {a.d}")
        if min(a.opt, a.select, a.val, a.horizon) < 1 or a.opt + a.select + a.val > MAX_STARTS:
            raise UserError(f"--opt, --select, --val and --horizon must be >= 1, with --opt + --select + --val <= "
                            f"{MAX_STARTS} (their reset seeds must not reach the nominal's), got {a.opt}, {a.select}, "
                            f"{a.val}, {a.horizon}")
        heights = a.heights or stage_heights(a.stages, a.max_height)
        if not all(0.0 <= h <= 0.4 for h in heights):
            raise UserError(f"--heights must be in [0, 0.4] m, got {heights}")
        if not (a.run / "model.zip").is_file():
            raise UserError(f"'{a.run}' has no final model.zip; pass a finished run folder")
        ensure_writable_dir(a.out)
        try:
            run = load_run(a.run)
        except ValueError as exc:
            raise UserError(f"run '{a.run}' cannot be loaded: {exc}") from None
        h = harvest(run, heights, a.opt, a.select, a.val, a.d, a.x_far, a.horizon, a.seed)
    except UserError as exc:
        print(f"error: {exc.shown(parser_flags(ap))}", file=__import__("sys").stderr)
        return 2
    save(h, a.out, a.run)
    print(f"wrote {a.out / 'harvest.npz'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
