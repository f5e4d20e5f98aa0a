"""The reference-trajectory buffer B = {(s_k, u_k, v_k)} written by ``bench cto``.

Format: two files side by side, ``buffer.npz`` (arrays) and ``buffer.json``
(manifest). Stage k's trajectory has ``length[k]`` = L_k control steps
(up to the first termination, or the whole horizon T); arrays are padded to T
with NaN after that.

``buffer.npz``
  ``qpos``     (M, T+1, 19)  trunk position 0:3, quaternion (w,x,y,z) 3:7, joints 7:19; index 0 = start
  ``qvel``     (M, T+1, 18)  trunk linear (world) 0:3, angular 3:6, joints 6:18
  ``obs``      (M, T+1, 55)  the env's observations along the trajectory (OBS_LAYOUT)
  ``actions``  (M, T, 12)    env actions in [-1, 1] (u_k); step t gives state t+1
  ``rewards``  (M, T)        env rewards
  ``params``   (M, dim)      CMA-ES keyframe vector that produced the actions
  ``height``, ``x``, ``objective``, ``returns`` (M,) float; ``length``, ``first_success_step`` (M,) int
  (-1 = never); ``is_success`` (M,) bool

``buffer.json``
  ``schema`` (1), ``kind`` ("cto-buffer"), ``task``, ``env_id``, ``env_kwargs`` (constructor
  kwargs, ``reset_noise_scale`` 0), ``reset_seed``, ``stages`` (one dict per stage: ``stage``,
  ``height``, ``x``, ``reset_options``, ``objective``, ``return``, ``is_success``, ``length``,
  ``first_success_step``, ``first_success_time_s``, ``min_up_z`` and ``min_up_z_until_success``
  (lowest trunk up-vector z over the trajectory / until the first success; the env terminates
  below 0.3), ``max_trunk_z``, ``terminated``), ``parametrisation``, ``objective`` (its formula),
  ``npz_sha256``, ``mujoco`` (the MuJoCo version that simulated it; buffers written before this key
  existed take it from the run's ``manifest.json`` beside them).

Schema 2 (CTO v2, ``bench cto --perturbations K``) adds to ``buffer.npz``
  ``perturb_joints`` (M, K, 12) rad and ``perturb_dv`` (M, K) m/s  the K perturbed starts of each
  stage's robust objective (see :mod:`bench.cto.robust`); ``robust_objective`` (M,) its best mean;
  ``plan`` (M, T, 12) the whole open-loop action plan over the horizon (``actions`` stops where
  the *nominal* rollout terminated, e.g. a fall after success; a perturbed start may succeed
  later); ``robust_rate`` (M,) and ``val_rate`` (M,) the plan's success rate from those starts
  and from ``val_trials`` fresh ones;
and to ``buffer.json`` a ``robustness`` block (noise sizes, how a start is perturbed, seeds) and
per stage ``robust_objective``, ``success_rate_opt``, ``success_rate_val``, ``val_successes``,
``val_trials``. Schema 3 (``bench cto --starts HARVEST``, :mod:`bench.cto.running`): running starts harvested from a
policy instead of perturbed standing ones. ``buffer.npz`` has schema 1's arrays plus
``robust_objective``, ``robust_rate``, ``val_rate``, ``plan`` (as schema 2) and each stage's stored
start ``start_state`` (M, S) (``mjSTATE_FULLPHYSICS``), ``start_warmstart`` (M, nv),
``start_prev_action`` (M, 12), ``start_sensordata`` (M, nsensordata); ``qpos[k, 0]`` is that
start. The replay resets the env with ``reset_options`` and then restores the start
(:func:`bench.cto.harvest.restore`); the ``robustness`` block names the harvest and its sets.
Everything of schema 1 keeps its meaning (the stored trajectory is the one from the
nominal, unperturbed start), so schema-1 readers of these keys work on both; schema-1 buffers load
as before.

The optimiser does not penalise a termination *after* success (success is latched, as in the
env), so many stored trajectories clear the block and then fall; ``first_success_step`` marks
where the useful part ends: imitate ``[0, first_success_step]`` (plus a few steps).

Replay: ``gym.make(env_id, **env_kwargs)``, ``env.reset(seed=reset_seed,
options=stages[k]["reset_options"])``, then ``env.step(actions[k, t])`` for
t < length[k] reproduces ``qpos[k, :L+1]`` bit for bit and ends with
``info["is_success"] == is_success[k]`` (see :meth:`Buffer.replay`) under the MuJoCo version that
recorded it; another MuJoCo release may change the last bits of a step (4.1.0 does for the committed
buffers), and :meth:`Buffer.version_note` then says so.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.errors import UserError

SCHEMA = 2  # written when the robust arrays are given; otherwise schema 1, as v0 wrote it
SCHEMAS = (1, 2, 3)
ROBUST_ARRAYS = ("perturb_joints", "perturb_dv", "robust_objective", "robust_rate", "val_rate", "plan")
# schema 3: running starts (bench.cto.running): the nominal start of each stage instead of the perturbations
HARVEST_ARRAYS = ("robust_objective", "robust_rate", "val_rate", "plan", "start_state", "start_warmstart",
                  "start_prev_action", "start_sensordata")
ARRAYS = ("qpos", "qvel", "obs", "actions", "rewards", "params", "height", "x", "objective", "returns",
          "length", "first_success_step", "is_success")


@dataclass
class Buffer:
    manifest: dict
    arrays: dict
    recorded_mujoco: str | None = None  # the MuJoCo version that simulated the trajectories, if known

    @property
    def task(self) -> str:
        return self.manifest["task"]

    @property
    def env_id(self) -> str:
        return self.manifest["env_id"]

    def __len__(self) -> int:
        return len(self.manifest["stages"])

    @property
    def schema(self) -> int:
        return int(self.manifest["schema"])

    @property
    def heights(self) -> np.ndarray:
        return self.arrays["height"]

    def plan(self, k: int) -> np.ndarray:
        """Stage k's open-loop actions as the perturbation table replays them: the whole plan
        (schema 2), else the stored actions up to the nominal rollout's end (schema 1)."""
        if "plan" in self.arrays:
            return self.arrays["plan"][k]
        return self.arrays["actions"][k, : int(self.arrays["length"][k])]

    def trajectory(self, k: int) -> dict:
        """Stage k's unpadded (s_k, u_k, v_k): qpos, qvel, obs (L+1, .), actions, rewards (L, .)."""
        L = int(self.arrays["length"][k])
        a = self.arrays
        return {"qpos": a["qpos"][k, : L + 1], "qvel": a["qvel"][k, : L + 1], "obs": a["obs"][k, : L + 1],
                "actions": a["actions"][k, :L], "rewards": a["rewards"][k, :L],
                "task": {"height": float(a["height"][k]), "x": float(a["x"][k])},
                "is_success": bool(a["is_success"][k]), "objective": float(a["objective"][k])}

    def for_height(self, h: float, among=None) -> int:
        """Index of the stage with the smallest height >= h (paper 000's rule), else the highest;
        ``among``: only these stage indices are candidates (all when None)."""
        ks = np.arange(len(self.heights)) if among is None else np.asarray(among, dtype=int)
        hs = self.heights[ks]
        idx = np.flatnonzero(hs >= h - 1e-9)
        return int(ks[idx[np.argmin(hs[idx])]]) if idx.size else int(ks[np.argmax(hs)])

    def make_env(self, **extra):
        import gymnasium as gym

        import envs  # noqa: F401

        return gym.make(self.env_id, **self.manifest["env_kwargs"], **extra)

    def replay(self, k: int, env=None) -> dict:
        """Replay stage k through env.step; returns qpos, is_success, terminated and whether
        the states match the stored ones exactly."""
        from envs.laikago import replay_actions

        own = env is None
        env = env or self.make_env()
        try:
            tr = self.trajectory(k)
            st = self.manifest["stages"][k]
            if "start_state" in self.arrays:  # schema 3: restore the harvested start, then step
                out = _replay_from_start(env, tr["actions"], self, k, st["reset_options"])
            else:
                out = replay_actions(env, tr["actions"], seed=self.manifest["reset_seed"],
                                     options=st["reset_options"])
        finally:
            if own:
                env.close()
        shaped = out["qpos"].shape == tr["qpos"].shape
        same = shaped and bool(np.array_equal(out["qpos"], tr["qpos"]))
        err = float(np.max(np.abs(out["qpos"] - tr["qpos"]))) if shaped else float("inf")
        return {**out, "states_match": same, "max_state_error": err}

    def version_note(self) -> str:
        """'' when this MuJoCo is the one that recorded the buffer (or that is unknown); otherwise one
        sentence naming both versions and how to replay bit for bit."""
        import mujoco

        if self.recorded_mujoco is None or self.recorded_mujoco == mujoco.__version__:
            return ""
        return (f"the buffer was recorded under MuJoCo {self.recorded_mujoco} and this machine has "
                f"{mujoco.__version__}; states replay bit for bit only under the recording version "
                f"(pip install mujoco=={self.recorded_mujoco})")


def _replay_from_start(env, actions, buf: Buffer, k: int, options: dict) -> dict:
    """``env.step`` replay of ``actions`` from stage k's stored start (schema 3)."""
    from bench.cto.harvest import restore

    a = buf.arrays
    restore(env, a["start_state"][k], a["start_warmstart"][k], a["start_prev_action"][k], options["height"],
            options["x"], a["start_sensordata"][k])
    qpos, infos, term = [env.unwrapped.data.qpos.copy()], [], False
    for u in actions:
        _, _, term, trunc, info = env.step(u)
        qpos.append(env.unwrapped.data.qpos.copy())
        infos.append(info)
        if term or trunc:
            break
    return {"qpos": np.array(qpos), "infos": infos, "terminated": bool(term),
            "is_success": bool(infos[-1]["is_success"]) if infos else False}


def _sha256(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


def save_buffer(path_npz: Path, manifest: dict, arrays: dict) -> None:
    """Write ``buffer.npz`` then ``buffer.json`` (with the npz's sha256), both atomically."""
    from bench.io import atomic_path, atomic_write_json

    path_npz = Path(path_npz)
    missing = [k for k in ARRAYS if k not in arrays]
    if missing:
        raise ValueError(f"buffer arrays missing: {missing}")
    names = _names(3 if all(k in arrays for k in HARVEST_ARRAYS) else 2 if all(k in arrays for k in ROBUST_ARRAYS) else 1)
    import mujoco

    bio = io.BytesIO()
    np.savez_compressed(bio, **{k: np.asarray(arrays[k]) for k in names})
    data = bio.getvalue()
    with atomic_path(path_npz) as tmp:
        tmp.write_bytes(data)
    atomic_write_json(path_npz.with_suffix(".json"), {**manifest, "schema": SCHEMAS[[_names(n) for n in SCHEMAS].index(names)],
                                                      "kind": "cto-buffer",
                                                      "npz_sha256": _sha256(data),
                                                      "mujoco": mujoco.__version__})


def load_buffer(path: Path | str, task: str | None = None) -> Buffer:
    """Load and validate a buffer (``buffer.npz`` / ``buffer.json`` / their folder).

    Raises :class:`bench.errors.UserError` with a one-line message when a file is
    missing, from another ``task``, or corrupt (checksum, shapes, values).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "buffer.npz"
    npz, js = p.with_suffix(".npz"), p.with_suffix(".json")
    for f in (npz, js):
        if not f.exists():
            raise UserError(f"CTO buffer file {f} does not exist; run `bench cto --task ...` first or "
                            f"pass the folder that holds buffer.npz and buffer.json")
    try:
        man = json.loads(js.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UserError(f"CTO buffer manifest {js} is not valid JSON ({exc}); rewrite it with `bench cto`") from None
    if not isinstance(man, dict) or man.get("kind") != "cto-buffer" or man.get("schema") not in SCHEMAS:
        raise UserError(f"{js} is not a CTO buffer manifest of schema {' or '.join(map(str, SCHEMAS))}; "
                        f"rewrite it with `bench cto`")
    if task is not None and man.get("task") != task:
        raise UserError(f"CTO buffer {npz} is for task '{man.get('task')}', not '{task}'; "
                        f"pass the buffer of the {task} run (results/cto/{task}/...)")
    data = npz.read_bytes()
    if _sha256(data) != man.get("npz_sha256"):
        raise UserError(f"CTO buffer {npz} is corrupt (checksum differs from {js.name}); "
                        f"restore it from git or rerun `bench cto`")
    try:
        with np.load(io.BytesIO(data)) as z:
            arrays = {k: z[k] for k in _names(man["schema"])}
    except (KeyError, ValueError, OSError, zipfile.BadZipFile) as exc:
        raise UserError(f"CTO buffer {npz} cannot be read ({type(exc).__name__}: {exc}); rerun `bench cto`") from None
    _validate(arrays, man, npz)
    return Buffer(man, arrays, recorded_mujoco=man.get("mujoco") or _run_mujoco(npz.parent))


def _names(schema: int) -> tuple:
    return ARRAYS + {1: (), 2: ROBUST_ARRAYS, 3: HARVEST_ARRAYS}[schema]


def _run_mujoco(folder: Path) -> str | None:
    """The MuJoCo version in the run manifest beside a buffer (buffers of before the ``mujoco`` key)."""
    try:
        return json.loads((folder / "manifest.json").read_text())["versions"]["mujoco"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _validate(a: dict, man: dict, npz: Path) -> None:
    def bad(msg):
        raise UserError(f"CTO buffer {npz} is inconsistent: {msg}; rerun `bench cto`")

    M = len(man.get("stages", []))
    if M < 1:
        bad("no stages")
    T = a["actions"].shape[1] if a["actions"].ndim == 3 else -1
    shapes = {"qpos": (M, T + 1, 19), "qvel": (M, T + 1, 18), "obs": (M, T + 1, 55), "actions": (M, T, 12),
              "rewards": (M, T)}
    for k, s in shapes.items():
        if a[k].shape != s:
            bad(f"{k} has shape {a[k].shape}, expected {s}")
    for k in ("height", "x", "objective", "returns", "length", "first_success_step", "is_success"):
        if a[k].shape != (M,):
            bad(f"{k} has shape {a[k].shape}, expected ({M},)")
    if "start_state" in a and a["start_state"].shape[0] != M:
        bad(f"start_state has {a['start_state'].shape[0]} rows, expected {M}")
    if "perturb_dv" in a:
        K = a["perturb_dv"].shape[1] if a["perturb_dv"].ndim == 2 else -1
        for k, s in {"perturb_joints": (M, K, 12), "perturb_dv": (M, K), "robust_objective": (M,),
                     "robust_rate": (M,), "val_rate": (M,), "plan": (M, T, 12)}.items():
            if a[k].shape != s:
                bad(f"{k} has shape {a[k].shape}, expected {s}")
        if not isinstance(man.get("robustness"), dict):
            bad("schema 2 manifest lacks its 'robustness' block")
    for k in range(M):
        L = int(a["length"][k])
        if not (1 <= L <= T):
            bad(f"stage {k} length {L} outside [1, {T}]")
        if not (np.all(np.isfinite(a["qpos"][k, : L + 1])) and np.all(np.isfinite(a["actions"][k, :L]))):
            bad(f"stage {k} has non-finite states or actions")
        if np.abs(a["actions"][k, :L]).max() > 1.0:
            bad(f"stage {k} has actions outside [-1, 1]")
        st = man["stages"][k]
        if not isinstance(st, dict) or not isinstance(st.get("height"), (int, float)) or "is_success" not in st:
            bad(f"stage {k} of the manifest lacks 'height' or 'is_success'")
        if abs(st["height"] - float(a["height"][k])) > 1e-12 or bool(st["is_success"]) != bool(a["is_success"][k]):
            bad(f"stage {k} manifest and arrays disagree")
