"""``--backend sb3|sbx``: which implementation of SB3's API trains a registry entry.

``sb3`` (the default) is the entry's own class (``AlgoEntry.class_path``: SB3 / sb3-contrib /
ours).  ``sbx`` is SBX (the ``sbx-rl`` package: SB3 in JAX, by SB3's maintainers, the same API),
for the entries that name an SBX class in ``AlgoEntry.backends``.  Both take the same registry
entry, presets and resolved hyperparameters (the SB3 class's schema, :func:`bench.config.algo_schema`);
for ``sbx`` the SBX class's own signature then decides what it takes (:func:`check_hyperparams`,
read with :mod:`inspect`, never ``eval``), so a hyperparameter SBX lacks is one error line, not a
silently different run.

A run records its ``backend`` and ``algo_class`` in the manifest and SBX's and JAX's versions
beside SB3's; every reader loads the model with the class the manifest names
(:func:`manifest_class`; manifests without ``backend`` are ``sb3``).

JAX's CPU threads: SBX is imported with ``XLA_FLAGS`` asking XLA for one intra-op thread
(``--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1``, the setting JAX's issue
tracker gives for single-threaded CPU runs) unless the variable already sets them, as the suite
runs torch on one thread by default; the flags only act when JAX is not imported yet.
"""

from __future__ import annotations

import inspect
import os
import sys
from importlib import metadata
from typing import Any

from bench.config import BACKENDS
from bench.errors import UserError
from bench.registry import ALGOS, AlgoEntry
from bench.runfolder import DEFAULT_BACKEND, manifest_backend  # noqa: F401 - public here too (the manifest's field)

# the packages a backend's manifest records beside provenance.PACKAGES (SB3's are there already)
BACKEND_PACKAGES = {"sb3": (), "sbx": ("sbx-rl", "jax", "jaxlib", "flax", "optax")}
ONE_THREAD_XLA_FLAGS = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
# SBX's policies take flax functions, SB3's torch classes: the same names (bench.config.ACTIVATIONS)
_FLAX_ACTIVATIONS = {"tanh": "tanh", "relu": "relu", "elu": "elu", "leaky_relu": "leaky_relu", "gelu": "gelu"}
# suite keys that become policy_kwargs of the same name (bench.config.model_kwargs)
_POLICY_KEYS = ("net_arch", "activation_fn", "log_std_init", "ortho_init")
#: sb3-contrib policy kwargs that SBX's policies take under other conventions: key -> (the SBX policy
#: kwargs it becomes, translation).  CrossQ's batch renormalisation: torch's momentum is the weight of
#: the new batch (sb3-contrib default 0.01), flax's the weight of the running average (SBX default
#: 0.99); sb3-contrib's one batch_norm switch covers actor and critic, SBX has one for each.
SBX_POLICY_TRANSLATIONS = {
    "batch_norm_momentum": ({"batch_norm_momentum"}, lambda m: {"batch_norm_momentum": 1.0 - m}),
    "batch_norm": ({"batch_norm", "batch_norm_actor"}, lambda on: {"batch_norm": on, "batch_norm_actor": on}),
}
# sb3-contrib policy kwargs SBX fixes (not a policy argument there): accepted only at SBX's value
_SBX_FIXED_POLICY_KWARGS = {"batch_norm_eps": 1e-3}  # sbx.common.jax_layers.BatchRenorm's epsilon

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "check_backend", "check_hyperparams", "class_path",
           "manifest_backend", "manifest_class", "model_class", "model_kwargs", "versions"]


def check_backend(backend: str, algo: AlgoEntry | None = None) -> None:
    """Raise :class:`UserError` for an unknown backend, a missing package, or an algorithm the
    backend does not implement."""
    if backend not in BACKENDS:
        raise UserError(f"unknown backend '{backend}'; use one of {', '.join(BACKENDS)}")
    if algo is not None:
        class_path(algo, backend)
    if backend == "sbx":
        import importlib.util

        if importlib.util.find_spec("sbx") is None:
            raise UserError("backend sbx needs the sbx-rl package (SB3 in JAX); install it with "
                            "`pip install sbx-rl` (or `pip install -e .[sbx]`)", settings=["backend"])


def class_path(algo: AlgoEntry, backend: str) -> str:
    """``"module:Class"`` of ``algo`` under ``backend``; :class:`UserError` when it has none."""
    if backend == DEFAULT_BACKEND:
        return algo.class_path
    if backend not in algo.backends:
        having = [a.name for a in ALGOS.values() if backend in a.backends]
        raise UserError(f"algorithm '{algo.name}' has no {backend} implementation ({backend} backs "
                        f"{', '.join(having)}); use backend {DEFAULT_BACKEND} or one of those algorithms",
                        settings=["backend"])
    return algo.backends[backend]


def model_class(algo: AlgoEntry, backend: str):
    """The class that builds and loads ``algo``'s models under ``backend``."""
    path = class_path(algo, backend)
    if backend == "sbx":
        _limit_jax_threads()
    module, _, attr = path.partition(":")
    import importlib

    return getattr(importlib.import_module(module), attr)


def manifest_class(manifest: dict[str, Any]):
    """The class a run's model loads with: its algorithm's under its recorded backend.  Raises
    ValueError (a reason to skip the run, as the readers treat a bad manifest) when that backend
    is unknown, not installed or does not implement the algorithm."""
    from bench.registry import get_algo

    try:
        algo, backend = get_algo(str(manifest["algo"])), manifest_backend(manifest)
        check_backend(backend, algo)
    except UserError as exc:
        raise ValueError(f"the run was trained with backend '{manifest.get('backend')}': {exc}") from None
    return model_class(algo, backend)


def versions(backend: str) -> dict[str, str]:
    """The backend's own packages and their installed versions (empty for ``sb3``)."""
    out = {}
    for name in BACKEND_PACKAGES.get(backend, ()):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def check_hyperparams(algo: AlgoEntry, hp: dict[str, Any], backend: str,
                      sources: dict[str, str] | None = None, varied=()) -> None:
    """Raise :class:`UserError` for the first resolved hyperparameter the backend's class does not
    take: a constructor argument of the SB3 class missing from SBX's signature that is set to
    anything but the SB3 default (or is in ``varied``, a search space's keys, whatever its value
    here), a policy it has no alias for, or a policy kwarg its policy class's signature lacks and
    cannot be translated to (:data:`SBX_POLICY_TRANSLATIONS`).  ``sources``: where each value came
    from, for the message."""
    if backend == DEFAULT_BACKEND:
        return
    from bench.config import SUITE_KEYS, algo_schema

    cls = model_class(algo, backend)
    name = f"{backend}'s {cls.__name__} ({_version_note(backend)})"
    schema, takes = algo_schema(algo.name), _init_params(cls)
    suite = set(SUITE_KEYS) | set(algo.extra_schema())
    where = sources or {}
    for key, value in hp.items():
        if key in suite or key in takes or key not in schema or (value == schema[key][1] and key not in varied):
            continue
        raise UserError(f"hyperparameter '{key}' ({value!r}, from {where.get(key, 'the spec')}) is not taken by "
                        f"{name}; remove it or train with backend {DEFAULT_BACKEND}", settings=["backend"])
    aliases = getattr(cls, "policy_aliases", {})
    if hp.get("policy") not in aliases:
        raise UserError(f"policy '{hp.get('policy')}' is not one of {name}'s ({', '.join(aliases)}); set "
                        f"policy to one of those or train with backend {DEFAULT_BACKEND}", settings=["backend"])
    policy_takes = _init_params(aliases[hp["policy"]])
    extra = hp.get("policy_kwargs_extra") or {}
    asked = [k for k in _POLICY_KEYS if hp.get(k) is not None] + list(extra)
    for key in asked:
        fixed = _SBX_FIXED_POLICY_KWARGS.get(key)
        if fixed is not None and key not in policy_takes and extra.get(key) != fixed:
            raise UserError(f"policy kwarg '{key}' ({extra.get(key)!r}, from "
                            f"{where.get('policy_kwargs_extra', 'the spec')}) has no counterpart in {name}, which "
                            f"fixes it at {fixed!r}; set it to {fixed!r}, remove it, or train with backend "
                            f"{DEFAULT_BACKEND}", settings=["backend"])
        if key not in policy_takes and key not in _SBX_FIXED_POLICY_KWARGS and not (
                key in SBX_POLICY_TRANSLATIONS and SBX_POLICY_TRANSLATIONS[key][0] <= policy_takes):
            raise UserError(f"policy kwarg '{key}' (from {where.get(key, where.get('policy_kwargs_extra', 'the spec'))}) "
                            f"is not taken by {name}'s {aliases[hp['policy']].__name__}; remove it or train with "
                            f"backend {DEFAULT_BACKEND}", settings=["backend"])


def model_kwargs(algo: AlgoEntry, hp: dict[str, Any], backend: str, action_dim: int | None = None) -> dict[str, Any]:
    """Constructor kwargs of ``algo``'s class under ``backend`` (checked by :func:`check_hyperparams`):
    the SB3 kwargs of :func:`bench.config.model_kwargs` with the arguments SBX lacks (all at SB3's
    defaults) dropped, the ones whose SBX default differs from the resolved value passed, and the
    activation as flax's function of the same name."""
    from bench.config import model_kwargs as sb3_kwargs

    kwargs = sb3_kwargs(algo.name, hp, action_dim)
    if backend == DEFAULT_BACKEND:
        return kwargs
    params = inspect.signature(model_class(algo, backend).__init__).parameters
    kwargs = {k: v for k, v in kwargs.items() if k in params}
    for key, value in hp.items():  # e.g. TD3's learning_rate: SB3 1e-3, SBX 3e-4 by default
        default = params[key].default if key in params else None
        if key in params and key not in kwargs and key not in ("policy", "env") and value != default:
            kwargs[key] = tuple(value) if key == "train_freq" and isinstance(value, list) else value
    if hp.get("activation_fn") is not None:
        import flax.linen as fnn

        kwargs["policy_kwargs"]["activation_fn"] = getattr(fnn, _FLAX_ACTIVATIONS[hp["activation_fn"]])
    policy = kwargs.get("policy_kwargs") or {}
    takes = _init_params(getattr(model_class(algo, backend), "policy_aliases", {}).get(hp.get("policy"), object))
    for key in [k for k in policy if k in _SBX_FIXED_POLICY_KWARGS and k not in takes]:
        del policy[key]  # at SBX's fixed value (check_hyperparams refused any other)
    for key, (needs, translate) in SBX_POLICY_TRANSLATIONS.items():
        if key in policy and needs <= takes:
            policy.update(translate(policy.pop(key)))
    return kwargs


def _init_params(cls) -> set[str]:
    return {n for n, p in inspect.signature(cls.__init__).parameters.items()
            if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}


def _version_note(backend: str) -> str:
    return ", ".join(f"{k} {v}" for k, v in versions(backend).items() if k == "sbx-rl") or backend


def _limit_jax_threads() -> None:
    """One XLA intra-op thread unless ``XLA_FLAGS`` says otherwise (effective before JAX's import)."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "jax" not in sys.modules and "xla_cpu_multi_thread_eigen" not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} {ONE_THREAD_XLA_FLAGS}".strip()
