"""bench report: success rate against env steps from eval.csv's is_success (envs that report it)."""

import pandas as pd

from bench.config import RunSpec
from bench.report.build import compute_report
from bench.report.render import write_report
from bench.train import train


def test_success_curves_count_the_evaluation_episodes_of_every_seed(tmp_path):
    runs = tmp_path / "runs"
    for algo, seed in (("ppo", 0), ("ppo", 1), ("a2c", 0)):
        train(RunSpec(env="ToyLoose-v0", algo=algo, seed=seed, timesteps=128, out=runs, eval_freq=64,
                      eval_episodes=6, overrides={"net_arch": [8], **({"n_steps": 64} if algo == "ppo" else {})},
                      progress=False))
    rep = compute_report(runs, reps=50, fast_reps=50)
    table = rep.tables["success_curves"]
    evals = pd.concat([pd.read_csv(p).assign(algo=p.parts[-3]) for p in runs.rglob("eval.csv")])
    expected = evals.groupby(["algo", "timesteps"])["is_success"].agg(["sum", "size"]).reset_index()
    got = table.merge(expected, on=["algo", "timesteps"])
    assert len(got) == len(expected) == len(table) >= 6  # every (algo, evaluation step) once
    assert list(table[table.algo == "ppo"]["timesteps"]) == [0, 64, 128]
    assert (got["successes"] == got["sum"]).all() and (got["episodes"] == got["size"]).all()
    assert list(table[table.algo == "ppo"]["n_seeds"]) == [2, 2, 2]
    assert ((table["lower"] <= table["estimate"]) & (table["estimate"] <= table["upper"])).all()
    out = tmp_path / "rep"
    write_report(rep, out)
    md = (out / "report.md").read_text()
    assert "figures/success_curves.png" in md and "records `is_success`" in md
    assert (out / "tables" / "success_curves.csv").is_file()


def test_no_success_curves_without_is_success(tmp_path):
    runs = tmp_path / "runs"
    train(RunSpec(env="Pendulum-v1", algo="ppo", seed=0, timesteps=64, out=runs, eval_freq=64, eval_episodes=1,
                  overrides={"net_arch": [8], "n_steps": 64}, progress=False))
    rep = compute_report(runs, reps=50, fast_reps=50)
    assert len(rep.tables["success_curves"]) == 0 and "success_curves" not in rep.figures
