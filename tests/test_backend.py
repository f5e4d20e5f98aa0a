"""--backend sb3|sbx (bench.backend): SBX's class trains, is recorded, reloads, evaluates and resumes;
what SBX lacks is one error line before anything is written.

The tests that train need sbx-rl, which is not in the `test` extra (with jaxlib and its
dependencies it adds about 600 MB): they skip without it (`pip install -e .[sbx]`)."""

import json

import pandas as pd
import pytest
from stable_baselines3.common.evaluation import evaluate_policy

import bench
from bench.backend import check_hyperparams, manifest_class, model_kwargs
from bench.cli import main
from bench.config import RunSpec, resolve_hyperparams
from bench.errors import UserError
from bench.evaluate import TEST_SEED_BASE
from bench.registry import get_algo
from bench.train import train

NEEDS_SBX = "sbx-rl (SB3 in JAX, ~600 MB with jaxlib) is not in the test extra; `pip install -e .[sbx]` to run this"
SMALL = ["--set", "learning_starts=100", "--set", "batch_size=32", "--set", "buffer_size=1000", "--set", "net_arch=[32]"]


def _sbx():
    return pytest.importorskip("sbx", reason=NEEDS_SBX)


def _spec(out, **kw):
    over = {"learning_starts": 100, "batch_size": 32, "buffer_size": 1000, "net_arch": [32]}
    base = dict(env="Pendulum-v1", algo="sac", seed=0, timesteps=512, out=out, overrides=over, eval_freq=256,
                eval_episodes=2, checkpoint_freq=256, progress=False, backend="sbx")
    base.update(kw)
    return RunSpec(**base)


def _train_error(capsys, out, algo: str, setting: str) -> str:
    """The one stderr line of `bench train --backend sbx --set SETTING`, which must exit 2."""
    assert main(["train", "--algo", algo, "--env", "Pendulum-v1", "--backend", "sbx", "--timesteps", "64",
                 "--out", str(out), "--set", setting]) == 2
    return capsys.readouterr().err.strip()


@pytest.mark.slow
def test_sbx_sac_run_records_its_backend_reloads_evaluates_and_resumes(tmp_path, capsys):
    sbx = _sbx()
    runs = tmp_path / "runs"
    assert main(["train", "--algo", "sac", "--env", "Pendulum-v1", "--backend", "sbx", "--timesteps", "512",
                 "--eval-freq", "256", "--eval-episodes", "2", "--checkpoint-freq", "256", "--out", str(runs),
                 "--quiet", *SMALL]) == 0
    run_dir = runs / "Pendulum-v1/sac/seed0"
    m = json.loads((run_dir / "manifest.json").read_text())
    assert (m["backend"], m["algo_class"], m["status"], m["steps_done"]) == ("sbx", "sbx:SAC", "complete", 512)
    assert m["versions"]["sbx-rl"] == sbx.__version__ and {"jax", "jaxlib", "flax"} <= set(m["versions"])
    assert pd.read_csv(run_dir / "eval.csv")["timesteps"].unique().tolist() == [0, 256, 512]

    # bench evaluate loads it with SBX's class; bench.load_run gives the same model and episodes
    assert main(["evaluate", "--runs", str(runs), "--episodes", "2", "--report-dir", str(tmp_path / "ev"), "--quiet"]) == 0
    episodes = pd.read_csv(tmp_path / "ev/episodes.csv")
    assert len(pd.read_csv(tmp_path / "ev/skipped.csv")) == 0
    assert episodes[["algo", "seed", "episode", "length"]].values.tolist() == [["sac", 0, 0, 200], ["sac", 0, 1, 200]]
    model, env = bench.load_run(run_dir)
    assert type(model) is sbx.SAC and model.num_timesteps == 512
    env.seed(TEST_SEED_BASE)  # bench evaluate's first test seed
    returns, _ = evaluate_policy(model, env, n_eval_episodes=1, deterministic=True, return_episode_rewards=True)
    assert returns[0] == pytest.approx(episodes["return"].iloc[0], rel=1e-5)

    # interrupted after its checkpoint at 256 steps, resumed with --backend sbx: the same 512 steps
    def boom(step, _returns):
        if step >= 512:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(_spec(tmp_path / "b"), on_eval=boom)
    cut = tmp_path / "b/Pendulum-v1/sac/seed0"
    assert json.loads((cut / "manifest.json").read_text())["checkpoint_steps"] == 256
    assert type(sbx.SAC.load(str(cut / "checkpoints/model.zip"), device="cpu")) is sbx.SAC
    assert (cut / "checkpoints/replay_buffer.npz").is_file()  # SBX keeps SB3's replay buffer: resumed with it
    with pytest.raises(UserError, match="trained with backend sbx, not sb3; pass backend sbx to continue it"):
        train(_spec(tmp_path / "b", resume=True, backend="sb3"))
    resumed = train(_spec(tmp_path / "b", resume=True))
    assert (resumed.manifest["status"], resumed.manifest["steps_done"]) == ("complete", m["steps_done"])
    assert [s["from_steps"] for s in resumed.manifest["sessions"]] == [0, 256]
    assert resumed.manifest["backend"] == "sbx"
    assert resumed.evals["timesteps"].tolist() == [0, 0, 256, 256, 512, 512]  # none twice


@pytest.mark.parametrize("command", [["train", "--env", "Pendulum-v1", "--timesteps", "64", "--out"],
                                     ["grid", "--envs", "Pendulum-v1", "--timesteps", "64", "--out"]])
def test_an_algorithm_sbx_lacks_is_one_error_line_and_writes_nothing(tmp_path, capsys, command):
    out = tmp_path / "runs"
    algo = ["--algo", "trpo"] if command[0] == "train" else ["--algos", "sac,trpo"]
    assert main([*command, str(out), *algo, "--backend", "sbx"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: algorithm 'trpo' has no sbx implementation (sbx backs sac, td3, tqc, crossq); "
                   "use --backend sb3 or one of those algorithms"]
    assert not out.exists()


def test_a_hyperparameter_sbx_lacks_is_refused_with_its_source(tmp_path, capsys):
    sbx = _sbx()
    out = tmp_path / "runs"
    for algo, cls in (("sac", "SAC"), ("tqc", "TQC")):  # SAC's and TQC's, both sb3 arguments SBX lacks
        assert _train_error(capsys, out, algo, "target_update_interval=2") == (
            f"error: hyperparameter 'target_update_interval' (2, from --set) is not taken by sbx's {cls} (sbx-rl "
            f"{sbx.__version__}); remove it or train with --backend sb3")
    # the same value at SB3's default is no setting at all: nothing to refuse, nothing passed
    hp = resolve_hyperparams("sac", "Pendulum-v1", "tuned", None, {"target_update_interval": 1})
    check_hyperparams(get_algo("sac"), hp, "sbx")
    assert "target_update_interval" not in model_kwargs(get_algo("sac"), hp, "sbx")
    with pytest.raises(UserError, match=r"policy kwarg 'ortho_init' .* is not taken by sbx's TD3 .*'s TD3Policy"):
        check_hyperparams(get_algo("td3"), {**resolve_hyperparams("td3", "Pendulum-v1"), "ortho_init": True}, "sbx")
    assert not out.exists()


def test_sbx_kwargs_keep_the_resolved_values_and_take_flax_activations():
    _sbx()
    import flax.linen as fnn

    hp = resolve_hyperparams("td3", "Pendulum-v1", "sb3", None, {"activation_fn": "tanh", "train_freq": [1, "episode"]})
    kwargs = model_kwargs(get_algo("td3"), hp, "sbx", action_dim=1)
    # SB3's TD3 default learning rate (1e-3) is the resolved value; SBX's own default is 3e-4
    assert kwargs["learning_rate"] == 1e-3 and kwargs["train_freq"] == (1, "episode")
    assert kwargs["policy_kwargs"]["activation_fn"] is fnn.tanh
    assert "optimize_memory_usage" not in kwargs  # an SB3 argument SBX does not take, at its default


def test_readers_load_the_class_the_manifest_names():
    from stable_baselines3 import SAC

    assert manifest_class({"algo": "sac"}) is SAC  # manifests written before --backend: sb3
    assert manifest_class({"algo": "sac", "backend": "sb3"}) is SAC
    with pytest.raises(ValueError, match="trained with backend 'jax2': unknown backend 'jax2'; use one of sb3, sbx"):
        manifest_class({"algo": "sac", "backend": "jax2"})
    with pytest.raises(ValueError, match="trained with backend 'sbx': algorithm 'ppo' has no sbx implementation"):
        manifest_class({"algo": "ppo", "backend": "sbx"})


def test_a_grid_cell_trained_with_another_backend_is_refused_not_skipped(tmp_path):
    _sbx()
    from bench.grid.run import plan
    from bench.grid.spec import from_dict

    data = {"envs": ["Pendulum-v1"], "algos": ["sac"], "seeds": [0], "timesteps": 64}
    sbx_grid = from_dict({**data, "backend": "sbx"}, name="t")
    assert [s.backend for s in sbx_grid.specs(tmp_path)] == ["sbx"] and sbx_grid.to_dict()["backend"] == "sbx"
    cell = tmp_path / "Pendulum-v1/sac/seed0"
    cell.mkdir(parents=True)
    hp = resolve_hyperparams("sac", "Pendulum-v1", "tuned", None, {})
    manifest = {"env": "Pendulum-v1", "algo": "sac", "seed": 0, "status": "complete", "steps_done": 64,
                "timesteps": 64, "hyperparams": hp}  # no backend: sb3
    (cell / "manifest.json").write_text(json.dumps(manifest, default=str))
    assert [c.action for c in plan(from_dict(data, name="t"), tmp_path)] == ["evaluate"]
    with pytest.raises(UserError, match=r"cell '.*seed0' was trained with backend sb3, the grid now gives sbx; "
                                        r"use another out, or force to retrain the grid"):
        plan(sbx_grid, tmp_path)
    assert [c.action for c in plan(sbx_grid, tmp_path, force=True)] == ["train"]


def test_crossq_batch_norm_kwargs_are_translated_to_sbx_conventions():
    _sbx()
    # sb3-contrib (torch): momentum is the new batch's weight and one switch covers actor and critic;
    # SBX (flax): momentum is the running average's weight, and the actor has its own switch
    hp = resolve_hyperparams("crossq", "Pendulum-v1", "sb3", None,
                             {"policy_kwargs_extra": {"batch_norm_momentum": 0.02, "batch_norm": False,
                                                      "batch_norm_eps": 0.001}})
    check_hyperparams(get_algo("crossq"), hp, "sbx")
    policy = model_kwargs(get_algo("crossq"), hp, "sbx", action_dim=1)["policy_kwargs"]
    assert policy == {"batch_norm_momentum": pytest.approx(0.98), "batch_norm": False, "batch_norm_actor": False}
    # SB3's own kwargs keep sb3-contrib's spelling
    from bench.config import model_kwargs as sb3_kwargs

    assert sb3_kwargs("crossq", hp, 1)["policy_kwargs"]["batch_norm_momentum"] == 0.02


def test_crossq_and_tqc_policy_kwargs_sbx_lacks_are_one_error_line(tmp_path, capsys):
    sbx = _sbx()
    out = tmp_path / "runs"
    assert _train_error(capsys, out, "crossq", "policy_kwargs_extra={batch_norm_eps: 1.0e-5}") == (
        f"error: policy kwarg 'batch_norm_eps' (1e-05, from --set) has no counterpart in sbx's CrossQ (sbx-rl "
        f"{sbx.__version__}), which fixes it at 0.001; set it to 0.001, remove it, or train with --backend sb3")
    with pytest.raises(UserError, match=r"policy kwarg 'batch_norm_momentum' .* is not taken by sbx's TQC"):
        check_hyperparams(get_algo("tqc"), {**resolve_hyperparams("tqc", "Pendulum-v1"),
                                            "policy_kwargs_extra": {"batch_norm_momentum": 0.01}}, "sbx")
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("algo, extra, attrs", [
    ("tqc", {"n_quantiles": 10}, {"n_quantiles": 10, "top_quantiles_to_drop_per_net": 3}),
    ("crossq", {"batch_norm_momentum": 0.02}, {"batch_norm_momentum": pytest.approx(0.98)}),
])
def test_sbx_tqc_and_crossq_train_record_their_class_and_load_with_plain_sbx(tmp_path, algo, extra, attrs):
    sbx = _sbx()
    over = {"learning_starts": 100, "batch_size": 32, "buffer_size": 1000, "net_arch": [32], "policy_kwargs_extra": extra}
    if algo == "tqc":
        over["top_quantiles_to_drop_per_net"] = 3
    result = train(_spec(tmp_path, algo=algo, timesteps=300, eval_freq=300, checkpoint_freq=0, overrides=over))
    cls = getattr(sbx, {"tqc": "TQC", "crossq": "CrossQ"}[algo])
    m = result.manifest
    assert (m["backend"], m["algo_class"], m["status"], m["steps_done"]) == ("sbx", f"sbx:{cls.__name__}",
                                                                            "complete", 300)
    model = cls.load(str(result.run_dir / "model.zip"), device="cpu")
    assert type(model) is cls and model.num_timesteps == 300
    assert {k: getattr(model.policy, k) for k in attrs} == attrs
    assert len(pd.read_csv(result.run_dir / "eval.csv")) == 4  # steps 0 and 300, 2 episodes each
