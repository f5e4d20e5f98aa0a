"""Search spaces: every registered algorithm's default file, layering with --space, constraints."""

from __future__ import annotations

import optuna
import pytest
import yaml

from bench.config import resolve_hyperparams
from bench.errors import UserError
from bench.registry import ALGOS, ENVS
from bench.tune.space import decode_params, load_space, midpoint, suggest

SEED001 = {"ppo": {"learning_rate", "gamma", "gae_lambda", "ent_coef"},
           "a2c": {"learning_rate", "gamma", "gae_lambda", "ent_coef"},
           "trpo": {"learning_rate", "gamma", "gae_lambda"}, "vpg": {"learning_rate", "gamma", "gae_lambda"},
           "sac": {"learning_rate", "gamma", "tau"}, "td3": {"learning_rate", "gamma", "tau"}}


def _env_for(algo: str) -> str:
    """Hopper-v5, or the first suite env the algorithm runs on (cto-rl: a Laikago task)."""
    entry = ALGOS[algo]
    runs_on = [e for e, env in ENVS.items() if entry.families is None or env.family in entry.families]
    return "Hopper-v5" if "Hopper-v5" in runs_on else runs_on[0]


@pytest.mark.parametrize("algo", list(ALGOS))
def test_default_space_covers_seed001_and_validates(algo):
    space = load_space(algo)
    if algo in SEED001:  # paper 001's algorithms: its parameters and the network
        assert SEED001[algo] | {"net_arch"} <= set(space.params)
    assert space.params["learning_rate"].log is True
    # every sampled point is a valid set of hyperparameters for the algo
    env = _env_for(algo)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    base = resolve_hyperparams(algo, env)
    for _ in range(5):
        hp = suggest(study.ask(), space, base)
        resolved = resolve_hyperparams(algo, env, overrides=hp)
        assert 0.9 <= resolved["gamma"] <= 0.9999
        for name, p in space.params.items():
            if p.type != "categorical" and name in resolved and not p.at_most:
                assert p.low <= resolved[name] <= p.high, name
    resolve_hyperparams(algo, env, overrides=midpoint(space, base))


def test_batch_size_never_exceeds_rollout():
    space = load_space("ppo")
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    seen_clip = False
    for _ in range(60):
        trial = study.ask()
        hp = suggest(trial, space, {"n_envs": 1})
        assert hp["batch_size"] <= hp["n_steps"] * 1
        seen_clip |= trial.params["batch_size"] != hp["batch_size"]
        study.tell(trial, 0.0)
    assert not seen_clip  # choices <= 256 <= smallest n_steps: no clipping needed by default
    hp = decode_params(space, {"n_steps": 256, "batch_size": 256}, {"n_envs": 1})
    assert hp["batch_size"] == 256
    narrow = space.params["n_steps"]
    narrow.choices = [16]
    hp = decode_params(space, {"n_steps": 16, "batch_size": 128}, {"n_envs": 2})
    assert hp["batch_size"] == 32  # clipped to n_steps * n_envs


def test_user_space_narrows_extends_and_removes(tmp_path):
    f = tmp_path / "narrow.yaml"
    f.write_text(yaml.safe_dump({"space": {"gamma": {"type": "float", "low": 0.95, "high": 0.99},
                                           "clip_range": {"type": "float", "low": 0.1, "high": 0.3},
                                           "net_arch": None},
                                 "fixed": {"n_epochs": 3}}))
    space = load_space("ppo", f)
    assert (space.params["gamma"].low, space.params["gamma"].high) == (0.95, 0.99)
    assert "clip_range" in space.params and "net_arch" not in space.params
    assert space.fixed["n_epochs"] == 3
    assert "learning_rate" in space.params  # the rest of the default space stays
    g = tmp_path / "only.yaml"
    g.write_text(yaml.safe_dump({"replace": True, "space": {"gamma": {"type": "float", "low": 0.9, "high": 0.99}}}))
    assert list(load_space("ppo", g).params) == ["gamma"]


def test_categorical_lists_round_trip():
    space = load_space("sac")
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3))
    trial = study.ask()
    hp = suggest(trial, space)
    assert isinstance(hp["net_arch"], list) and isinstance(trial.params["net_arch"], str)
    assert decode_params(space, trial.params)["net_arch"] == hp["net_arch"]


@pytest.mark.parametrize("content, message", [
    ({"space": {"gamma": {"type": "uniform", "low": 0, "high": 1}}}, "type one of float, int, categorical"),
    ({"space": {"gamma": {"type": "float", "low": 0.99, "high": 0.9}}}, "low 0.99 > high 0.9"),
    ({"space": {"learning_rate": {"type": "float", "low": 0, "high": 1, "log": True}}}, "low must be > 0"),
    ({"space": {"batch_size": {"type": "categorical", "choices": [8], "at_most": "__import__('os')"}}},
     "at_most must be a product"),
    ({"algo": "sac", "space": {}}, "is for algo 'sac', not 'ppo'"),
    ({"spaces": {}}, "unknown top-level key(s) spaces"),
])
def test_bad_space_files_are_one_line_errors(tmp_path, content, message):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(content))
    with pytest.raises(UserError) as err:
        load_space("ppo", f)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_missing_space_file(tmp_path):
    with pytest.raises(UserError, match="does not exist; pass an existing YAML file to space or a packaged "
                                        "search-space name .*paper-tpe_ppo") as err:
        load_space("ppo", tmp_path / "nope.yaml")
    assert "seed001" not in str(err.value)  # the names now, not the old ones


@pytest.mark.parametrize("algo", ["ppo", "a2c", "sac", "td3"])
def test_seed001_spaces_by_name_are_exactly_seed001s_parameters_and_hold_its_optimum(algo):
    """--space seed001_<algo>: only the hyperparameters paper 001 tuned, with its Table 1 optimum inside."""
    from pathlib import Path

    space = load_space(algo, Path(f"seed001_{algo}"))
    assert set(space.params) == SEED001[algo]
    table1 = resolve_hyperparams(algo, "BipedalWalker-v3", "seed001")
    for name, p in space.params.items():
        assert p.low <= table1[name] <= p.high, (name, table1[name])
    assert space.fixed == ({"buffer_size": 300000} if algo in ("sac", "td3") else {})
    with pytest.raises(UserError, match="is for algo 'ppo', not 'sac'"):
        load_space("sac", Path("seed001_ppo"))


@pytest.mark.parametrize("algo", ["ppo", "a2c", "sac", "td3"])
def test_an_old_space_name_loads_the_same_file_as_its_new_name(algo):
    """Paper 001's spaces are paper-tpe_<algo> (named after their preset, <preset>_<algo>); the old names
    seed001_<algo> follow the preset's old name (bench.config.PRESET_ALIASES) to the same file."""
    from pathlib import Path

    from bench.tune.space import packaged_name, packaged_spaces, space_aliases

    old, new = load_space(algo, Path(f"seed001_{algo}")), load_space(algo, Path(f"paper-tpe_{algo}"))
    assert old.to_dict() == new.to_dict() and old.sources == new.sources == [f"studies/paper-tpe_{algo}.yaml"]
    assert packaged_name(f"seed001_{algo}") == f"paper-tpe_{algo}" and packaged_name(algo) == algo
    assert f"paper-tpe_{algo}" in packaged_spaces() and not any(n.startswith("seed") for n in packaged_spaces())
    assert space_aliases()[f"seed001_{algo}"] == f"paper-tpe_{algo}"


def test_the_committed_studies_resolve_their_old_preset_and_space_names_as_recorded(tmp_path):
    """results/seed001-tune/studies.journal (read from a copy: opening a journal may write beside it):
    each study's recorded space is what its old and its new space name load, and its best file, resolved
    through its recorded preset seed001, holds the hyperparameters committed in reports/seed001/tune/."""
    import shutil
    from pathlib import Path

    from bench.tune.report import best_file_data
    from bench.tune.storage import open_storage

    root = Path(__file__).resolve().parents[2]
    shutil.copy(root / "results" / "seed001-tune" / "studies.journal", tmp_path / "s.journal")
    storage = open_storage(str(tmp_path / "s.journal"))
    names = sorted(s.study_name for s in optuna.get_all_study_summaries(storage))
    assert names == [f"{a}-BipedalWalker-v3" for a in ("a2c", "ppo", "sac", "td3")]
    for name in names:
        study = optuna.load_study(study_name=name, storage=storage)
        algo = study.user_attrs["algo"]
        assert study.user_attrs["preset"] == "seed001"
        assert study.user_attrs["space"] == load_space(algo, Path(f"seed001_{algo}")).to_dict() \
            == load_space(algo, Path(f"paper-tpe_{algo}")).to_dict()
        committed = yaml.safe_load((root / "reports" / "seed001" / "tune" / name / "best.yaml").read_text())
        data = best_file_data(study)
        assert (data["preset"], data["trial"]) == ("seed001", committed["trial"])
        assert data["hyperparams"] == committed["hyperparams"]


def test_tune_figures_use_the_suite_style_and_say_what_they_show(tmp_path):
    """History, contour and importances: suite size (>= 800 px), titled; the contour says that it
    shows complete trials only (Optuna's contour interpolates COMPLETE trials)."""
    import optuna
    import pandas as pd

    from bench.report.style import MIN_WIDTH_PX
    from bench.tune.report import plot_contour, plot_history, plot_importances

    study = optuna.create_study(study_name="s", direction="maximize")
    for i, (lr, g) in enumerate([(1e-4, 0.9), (1e-3, 0.95), (3e-3, 0.99), (5e-4, 0.97)]):
        study.enqueue_trial({"learning_rate": lr, "gamma": g})
        study.optimize(lambda t: t.suggest_float("learning_rate", 1e-5, 1e-2, log=True)
                       + t.suggest_float("gamma", 0.8, 0.999), n_trials=1)
    df = pd.DataFrame({"number": [0, 1, 2], "state": ["COMPLETE", "PRUNED", "COMPLETE"],
                       "value": [1.0, None, 2.0], "last_intermediate": [None, 0.5, None]})
    for ax in (plot_history(df, title="s: optimisation history"), plot_contour(study),
               plot_importances({"learning_rate": 0.7, "gamma": 0.3})):
        fig = ax.get_figure()
        assert fig.get_size_inches()[0] * fig.dpi >= MIN_WIDTH_PX - 1
        assert ax.get_title()
    assert "4 complete trials of 4" in plot_contour(study).get_title()


def test_table2_rows_name_the_retrained_seeds_and_fall_back_to_positions():
    from bench.tune.final import FINAL_ATTR
    from bench.tune.report import test_table

    def study(value, seeds, means):
        st = optuna.create_study(direction="maximize")
        st.add_trial(optuna.trial.create_trial(value=value, params={}, distributions={}))
        st.set_user_attr(FINAL_ATTR, {"seeds": seeds, "seed_means": means, "episodes": 10, "timesteps": 100,
                                      "mean": sum(means) / len(means), "std": None})
        return st

    same = test_table({"ppo": study(5.0, [2, 3], [1.0, 3.0]), "a2c": study(-1.0, [2, 3], [-2.0, -4.0])})
    assert same.index[:2].tolist() == ["Seed 2 (mean of its 10 test episodes)", "Seed 3 (mean of its 10 test episodes)"]
    assert same.loc["Mean over seeds"].tolist() == [2.0, -3.0]
    assert same.loc["Best tuning objective (best of N: optimistic)"].tolist() == [5.0, -1.0]
    mixed = test_table({"ppo": study(5.0, [2, 3], [1.0, 3.0]), "a2c": study(-1.0, [7], [-2.0])})
    assert mixed.index[:2].tolist() == ["Retrained run 1 (mean of its 10 test episodes)",
                                        "Retrained run 2 (mean of its 10 test episodes)"]
    assert mixed["A2C"].isna().tolist()[:2] == [False, True]
