"""Curricular trajectory optimisation (paper 000's CTO): CMA-ES over open-loop keyframes on a
curriculum of block heights, producing the reference-trajectory buffer CTO-RL imitates.

* :mod:`bench.cto.trajectory` parametrisation and objective (documented choices)
* :mod:`bench.cto.optimize`   CMA-ES stages, curriculum, vanilla baseline, checkpoints, step sizes
* :mod:`bench.cto.buffer`     buffer format, :func:`load_buffer` with validation, replay
* :mod:`bench.cto.run`        orchestration of ``bench cto`` (run folders, manifests)
* :mod:`bench.cto.report`     comparison table, curves, picture strip
* :mod:`bench.cto.measure`    evaluation rate vs raw ``mujoco.rollout``
"""
