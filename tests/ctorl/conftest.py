import pytest

from bench.registry import get_algo, get_env


@pytest.fixture
def make_wrapped():
    """make_wrapped(env_id, training=True, **hp): the cto-rl wrapper around a noise-free env."""
    from bench.config import resolve_hyperparams

    made = []

    def _make(env_id="LaikagoJumpUp-v0", training=True, noise=0.0, **hp):
        entry = get_env(env_id)
        full = resolve_hyperparams("cto-rl", env_id, overrides=hp)
        env = get_algo("cto-rl").wrap_env(entry.make(reset_noise_scale=noise), full, entry, training=training)
        made.append(env)
        return env

    yield _make
    for env in made:
        env.close()


@pytest.fixture
def make_v1(make_wrapped):
    """make_v1(...): make_wrapped with the v1 wrapper (the paper 000 campaign's, bench.ctorl.imitation)."""
    return lambda *a, **hp: make_wrapped(*a, **{"imitation": "v1", **hp})
