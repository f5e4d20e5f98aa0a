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
    with pytest.raises(UserError, match="trained with --backend sbx, not sb3; pass --backend sbx to continue it"):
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
    assert main(["train", "--algo", "sac", "--env", "Pendulum-v1", "--backend", "sbx", "--timesteps", "64",
                 "--out", str(out), "--set", "target_update_interval=2"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"error: hyperparameter 'target_update_interval' (2, from --set) is not taken by sbx's SAC (sbx-rl "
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
    with pytest.raises(UserError, match=r"cell '.*seed0' was trained with --backend sb3, the grid now gives sbx; "
                                        r"use another --out, or --force to retrain the grid"):
        plan(sbx_grid, tmp_path)
    assert [c.action for c in plan(sbx_grid, tmp_path, force=True)] == ["train"]
