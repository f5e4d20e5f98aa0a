"""The step kinds beyond bench grid / evaluate / report (bench.campaign.kinds): a module step
(bench.ctorl.curves) and a script step (scripts/cto-rl/variants.py) on committed inputs read from the
repository, writing only under the root, with the committed numbers; bad module, script, copy and cto
steps are one error line with nothing written."""

from pathlib import Path

import pandas as pd
import pytest

from bench.cli import main
from bench.io import read_json

ROOT = Path(__file__).resolve().parents[2]
RUN = "results/cto-rl/ablation/rsi"  # a committed 500k run (16 envs' monitor files)
CURVES = f"""steps:
  - kind: module
    module: bench.ctorl.curves
    runs: {RUN}
    from_repository: [{RUN}]
    out: reports/curves
    outputs: [reports/curves/success_vs_steps.csv]
  - kind: script
    script: scripts/cto-rl/variants.py
    episodes: [reports/cto-rl/ablation/evaluate/episodes.csv]
    paths: [episodes]
    from_repository: [reports/cto-rl/ablation/evaluate/episodes.csv]
    out: reports/variants
    outputs: [reports/variants/variants.csv]
"""


def test_a_module_and_a_script_step_read_committed_runs_and_write_the_committed_tables_under_the_root(
        tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)  # from_repository paths are read from the repository, as a campaign run there does
    (tmp_path / "c.yaml").write_text(CURVES)
    root = tmp_path / "root"
    assert main(["campaign", "run", str(tmp_path / "c.yaml"), "--root", str(root)]) == 0
    out = capsys.readouterr().out
    assert f"step module (left): python -m bench.ctorl.curves --runs {RUN} --out {root}/reports/curves" in out
    assert f"step script (left): python scripts/cto-rl/variants.py --episodes reports/cto-rl/ablation" in out
    got = pd.read_csv(root / "reports/curves/success_vs_steps.csv")
    committed = pd.read_csv(ROOT / "reports/cto-rl/ablation/curves/rsi/success_vs_steps.csv")
    pd.testing.assert_frame_equal(got, committed)  # the committed curve, recomputed from the committed run
    assert len(got) == 6 and got["steps"].max() == 503_808  # 100k bins of the run's 503 808 steps
    variants = pd.read_csv(root / "reports/variants/variants.csv")
    committed = pd.read_csv(ROOT / "reports/cto-rl/ablation/variants/variants.csv")
    assert set(variants["variant"]) < set(committed["variant"])  # the ablation's half of the committed table
    pd.testing.assert_frame_equal(variants.reset_index(drop=True), committed[committed["variant"].isin(
        variants["variant"])].reset_index(drop=True))
    state = read_json(root / "campaign-c.json")["steps"]
    assert state["module"]["outputs"] == [str(root / "reports/curves/success_vs_steps.csv")]
    assert state["script"]["argv"][:2] == ["python", "scripts/cto-rl/variants.py"]
    assert main(["campaign", "status", str(tmp_path / "c.yaml"), "--root", str(root)]) == 0
    assert [line.split()[:2] for line in capsys.readouterr().out.splitlines()] == [["module", "done"],
                                                                                   ["script", "done"]]
    (root / "reports/curves/success_vs_steps.csv").unlink()  # a module step's output is what the skip rule checks
    assert main(["campaign", "status", str(tmp_path / "c.yaml"), "--root", str(root)]) == 0
    assert capsys.readouterr().out.split()[1:4] == ["stale", "its", "output"]


MODULE = "steps:\n  - kind: module\n    module: MOD\n    out: o\n    outputs: [o/x.csv]\n"
SCRIPT = "steps:\n  - kind: script\n    script: SCRIPT\n    out: o\n    outputs: [o/x.csv]\n"


@pytest.mark.parametrize("text, message", [
    (MODULE.replace("MOD", "os.path"), "step 'module': module 'os.path' is not under bench.; a module step runs "
                                       "only the suite's own `python -m bench.<...>` entry points"),
    (MODULE.replace("MOD", "bench.errors"), "module 'bench.errors' has no main(argv)"),
    (MODULE.replace("MOD", "bench.nope"), "module 'bench.nope' cannot be imported"),
    (MODULE.replace("MOD", "bench.ctorl.curves").replace("    outputs: [o/x.csv]\n", ""),
     "step 'module' (module) needs 'outputs'; add it"),
    (SCRIPT.replace("SCRIPT", "bench/cli.py"), "script 'bench/cli.py' is not a Python file under scripts/"),
    (SCRIPT.replace("SCRIPT", "scripts/../bench/cli.py"), "is not a Python file under scripts/"),
    (SCRIPT.replace("SCRIPT", "scripts/nope.py"), "script 'scripts/nope.py' does not exist"),
    (SCRIPT.replace("SCRIPT", "scripts/cto-rl/track.py").replace("outputs: [o/x.csv]", "outputs: [/abs/x.csv]"),
     "'outputs' must be a path relative to the repository root"),
    (SCRIPT.replace("SCRIPT", "scripts/cto-rl/track.py") + "    from_repository: [elsewhere]\n",
     "'from_repository' must list paths the step's settings name"),
    ("steps:\n  - kind: copy\n    source: a\n", "step 'copy' (copy) needs 'out'; add it"),
    ("steps:\n  - kind: cto\n    task: hurdle\n    replay: b\n    out: o\n",
     "has setting 'replay' (its kind is cto); a check that is no step of a study"),
    ("steps:\n  - kind: cto\n    task: hurdle\n    robustness: b\n", "step 'cto' (cto) needs 'report_dir'"),
    ("steps:\n  - kind: tune\n    storage: s.journal\n    out: o\n", "step 'tune' (tune) needs 'report_dir'"),
    ("steps:\n  - kind: evaluate\n    variants: [a]\n    runs: r\n    report_dir: e\n",
     "'variants' needs {variant} in a setting"),
])
def test_a_bad_step_of_a_new_kind_is_one_error_line_and_writes_nothing(tmp_path, capsys, text, message):
    (tmp_path / "c.yaml").write_text(text)
    assert main(["campaign", "run", str(tmp_path / "c.yaml"), "--root", str(tmp_path / "root")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: campaign ") and len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "root").exists()


def test_a_copy_whose_source_is_missing_stops_before_writing(tmp_path, capsys):
    (tmp_path / "c.yaml").write_text("steps:\n  - kind: copy\n    source: results/a\n    out: results/a.1M\n")
    root = tmp_path / "root"
    assert main(["campaign", "run", str(tmp_path / "c.yaml"), "--root", str(root)]) == 2
    err = capsys.readouterr().err
    assert err == (f"error: campaign c, step 'copy': copy source '{root}/results/a' is no finished grid folder "
                   f"(no grid.json); run the grid step that writes it first\n")
    assert not (root / "results").exists() and not (root / "campaign-c.json").exists()


def test_tune_and_cto_steps_are_their_commands_argv_with_paths_under_the_root(tmp_path, capsys):
    (tmp_path / "c.yaml").write_text(
        "x-budget: &budget {timesteps: 400, eval_freq: 200}\nsteps:\n"
        "  - kind: tune\n    algo: ppo\n    env: Pendulum-v1\n    <<: *budget\n    trials: 2\n"
        "    storage: results/s.journal\n    out: results/tune\n    report_dir: reports/tune\n"
        "  - kind: cto\n    task: jumpup\n    robustness: results/cto/jump_up/curricular\n"
        "    from_repository: [results/cto/jump_up/curricular]\n    report_dir: reports/cto\n")
    assert main(["campaign", "show", str(tmp_path / "c.yaml"), "--root", "R"]) == 0
    assert [line for line in capsys.readouterr().out.splitlines() if not line.startswith("#")] == [
        "bench tune --timesteps 400 --eval-freq 200 --algo ppo --env Pendulum-v1 --trials 2 --storage "
        "R/results/s.journal --out R/results/tune --report-dir R/reports/tune",
        "bench cto --task jumpup --robustness results/cto/jump_up/curricular --report-dir R/reports/cto"]
    from bench.campaign.spec import load_campaign
    from bench.commands.campaign import step_parser
    from bench.campaign.run import outputs

    parser, parse = step_parser("c", Path("R"))
    steps = load_campaign(tmp_path / "c.yaml").commands(parser, Path("R"))
    assert [outputs(s, parse(s, argv)) for s, argv in steps] == [
        [Path("R/reports/tune/ppo-Pendulum-v1/summary.md")], [Path("R/reports/cto/jump_up_robustness.json")]]
