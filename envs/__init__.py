"""Our own MuJoCo environments. ``import envs`` registers them with Gymnasium.

String entry points only: importing this package imports neither MuJoCo nor
the environment module; ``gymnasium.make`` does that on first use.

Versions (Gymnasium's ``-vN``): ``v0`` is paper 000's env as the committed v0
results used it (physics dt 2 ms x 15 substeps); ``v1`` is the same task with
physics at 5 ms x 6 substeps (the same 30 ms control step, 600-step / 18 s
horizon) and contact time constant 2 x dt (``V1_KWARGS``), about 2x faster.
"""

from gymnasium.envs.registration import register, registry

ENV_IDS = ("LaikagoJumpUp-v0", "LaikagoHurdle-v0", "LaikagoJumpUp-v1", "LaikagoHurdle-v1")

#: valid closed ranges of the task parameters (paper 000: block height 0-0.4 m,
#: position 0-10 m); ``reset(options=...)`` and the constructor reject anything
#: else, and bench's registry reads them from here (``EnvEntry.task_params``).
TASK_PARAM_RANGES = {"height": (0.0, 0.4), "x": (0.0, 10.0)}

#: constructor arguments that make a v1 env out of the v0 class (the class
#: defaults are v0's: the MJCF's 2 ms and solref 0.004 s, 15 substeps)
V1_KWARGS = {"timestep": 0.005, "frame_skip": 6, "contact_timeconst": 0.01}

#: (physics timestep s, substeps per 30 ms control step) of each version
PHYSICS = {"v0": (0.002, 15), "v1": (0.005, 6)}

_SPECS = {
    "LaikagoJumpUp-v0": ("envs.laikago:LaikagoJumpUpEnv", {}),
    "LaikagoHurdle-v0": ("envs.laikago:LaikagoHurdleEnv", {}),
    "LaikagoJumpUp-v1": ("envs.laikago:LaikagoJumpUpEnv", V1_KWARGS),
    "LaikagoHurdle-v1": ("envs.laikago:LaikagoHurdleEnv", V1_KWARGS),
}

for _id, (_entry, _kwargs) in _SPECS.items():
    if _id not in registry:
        # 600 steps of 0.03 s = 18 s; see envs.laikago.MAX_EPISODE_STEPS
        register(id=_id, entry_point=_entry, max_episode_steps=600, kwargs=dict(_kwargs))

__all__ = ["ENV_IDS", "PHYSICS", "TASK_PARAM_RANGES", "V1_KWARGS"]
