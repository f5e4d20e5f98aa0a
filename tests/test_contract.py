"""One contract for every registry entry: each algorithm trains on each suite env at a
smoke budget, its run folder loads with the plain library class, and `bench evaluate`
turns the folders into the three tables in three formats."""

import json

import pandas as pd
import pytest

from bench.config import RunSpec
from bench.evaluate import evaluate_runs
from bench.registry import ALGOS, ENVS
from bench.train import train

pytestmark = pytest.mark.slow  # the quick check (pytest -m "not slow") leaves it out

# the Gymnasium-family suite envs (Laikago's 600-step evaluation episodes would make this slow;
# tests/envs and tests/ctorl train on them)
GYM_ENVS = [e for e, entry in ENVS.items() if entry.family in ("box2d", "mujoco")]


def _runs_on(algo: str, env: str) -> bool:
    families = ALGOS[algo].families
    return families is None or ENVS[env].family in families


# Every registered algorithm on the cheapest env it runs on (Hopper-v5 where it can), and every env
# with one on-policy and one off-policy algorithm: a new entry of either kind is covered for free,
# without the full cross product (63 pairs, ~4x the time: Ant's and Humanoid's long episodes).
CHEAP_ENV = "Hopper-v5"
ENV_PROBES = ("ppo", "sac")


def _pairs() -> list[tuple[str, str]]:
    pairs = set()
    for algo in ALGOS:
        envs = [e for e in GYM_ENVS if _runs_on(algo, e)]
        if envs:
            pairs.add((CHEAP_ENV if CHEAP_ENV in envs else envs[0], algo))
    for env in GYM_ENVS:
        pairs.update((env, a) for a in ENV_PROBES if _runs_on(a, env))
    return sorted(pairs, key=lambda p: (GYM_ENVS.index(p[0]), p[1]))


PAIRS = _pairs()
GYM_ALGOS = sorted({a for _e, a in PAIRS})
STEPS = 256


@pytest.fixture(scope="module")
def smoke_root(tmp_path_factory):
    return tmp_path_factory.mktemp("contract")


@pytest.fixture(scope="module")
def trained(smoke_root):
    """``trained(env)``: that env's smoke runs, trained on first use, so no single test (and its
    timeout) pays for the whole registry: long evaluation episodes (BipedalWalker's 1600 steps,
    Ant's and Swimmer's 1000) add up. Evaluated at steps 0 and 256 only."""
    cache: dict[str, dict] = {}

    def get(env: str) -> dict:
        if env not in cache:
            cache[env] = {algo: train(RunSpec(env=env, algo=algo, seed=0, timesteps=STEPS, out=smoke_root / "results",
                                              overrides=dict(ALGOS[algo].smoke, net_arch=[16]), eval_freq=STEPS,
                                              eval_episodes=1, progress=False))
                          for e, algo in PAIRS if e == env}
        return cache[env]

    return get


def test_pairs_follow_the_registry():
    assert len(GYM_ENVS) >= 4 and {"ppo", "sac", "vpg"} <= set(GYM_ALGOS)
    # issue 30's entries are picked up from the registry, not listed here
    assert {"Ant-v5", "Humanoid-v5", "Swimmer-v5"} <= set(GYM_ENVS) and {"tqc", "crossq", "ppo-lstm"} <= set(GYM_ALGOS)
    # every algorithm that runs on a Gymnasium-family env, and every such env, is in the contract
    assert set(GYM_ALGOS) == {a for a in ALGOS if any(_runs_on(a, e) for e in GYM_ENVS)}
    assert {e for e, _a in PAIRS} == set(GYM_ENVS)
    assert all((e, "ppo") in PAIRS and (e, "sac") in PAIRS for e in GYM_ENVS)
    # cto-rl declares the laikago family only, so it is not trained here (tests/ctorl does)
    assert "cto-rl" not in GYM_ALGOS and ALGOS["cto-rl"].families == ("laikago",)


@pytest.mark.parametrize("env, algo", PAIRS)
def test_every_algo_trains_on_every_env(trained, env, algo):
    r = trained(env)[algo]
    m = json.loads((r.run_dir / "manifest.json").read_text())
    assert m["status"] == "complete" and m["env"] == env and m["algo"] == algo
    assert m["steps_done"] >= STEPS
    ev = pd.read_csv(r.run_dir / "eval.csv")
    assert ev["timesteps"].iloc[0] == 0 and ev["timesteps"].iloc[-1] == m["steps_done"]
    cls = ALGOS[algo].load_class()
    model = cls.load(r.run_dir / "model.zip", device="cpu")
    assert model.num_timesteps == m["steps_done"]
    assert (r.run_dir / "vecnormalize.pkl").is_file() == bool(m["hyperparams"]["normalize"])


@pytest.mark.timeout(1800)  # alone (-k), it trains every pair first
def test_evaluate_writes_tables_in_three_formats(trained, smoke_root):
    for env in GYM_ENVS:
        trained(env)
    # a broken run and an unfinished run are listed, not fatal
    broken = smoke_root / "results" / "Hopper-v5" / "ppo" / "seed9"
    broken.mkdir(parents=True)
    (broken / "manifest.json").write_text("{not json")
    out = evaluate_runs(smoke_root / "results", episodes=2, out=smoke_root / "reports", progress=False)
    assert len(out.episodes) == len(PAIRS) * 2
    reports = smoke_root / "reports"
    for env in GYM_ENVS:
        for ext in ("csv", "md", "tex"):
            assert (reports / f"test_rewards_{env}.{ext}").is_file()
        table = pd.read_csv(reports / f"test_rewards_{env}.csv", index_col=0)
        assert list(table.index) == ["Test-1", "Test-2", "Mean (1-2)"]
        algos = [a for e, a in PAIRS if e == env]
        assert sorted(table.columns) == sorted(algos)
        sub = out.episodes[out.episodes["env"] == env]
        for algo in algos:
            assert table.loc["Mean (1-2)", algo] == pytest.approx(sub[sub["algo"] == algo]["return"].mean())
    agg = pd.read_csv(reports / "aggregate.csv")
    assert len(agg) == len(PAIRS) and (agg["n_episodes"] == 2).all()
    assert "\\begin{tabular}" in (reports / "aggregate.tex").read_text()
    assert "| env" in (reports / "aggregate.md").read_text()
    skipped = pd.read_csv(reports / "skipped.csv")
    assert skipped["run_dir"].tolist() == ["Hopper-v5/ppo/seed9"]  # relative to --runs (bench.paths)
    assert "unreadable manifest.json" in skipped["reason"].iloc[0]
