"""Campaign files (bench.campaign.spec): the shipped ones load and their commands parse; bad files,
step names and settings are one error line naming what to fix, with nothing written."""

import shlex
from pathlib import Path

import pandas as pd
import pytest

from bench.campaign.spec import load_campaign, shipped_campaigns
from bench.cli import build_parser, main
from bench.grid.spec import load_grid
from bench.io import read_json

ROOT = Path(__file__).resolve().parents[2]

STEP = "  - name: train\n    kind: grid\n    grid: smoke\n    out: results/s\n"
ONE = "steps:\n" + STEP  # a campaign of one grid step
ABLATION = ONE.replace("smoke", "cto-rl-ablation")


def _write(tmp_path, text: str) -> str:
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return str(path)


def test_the_shipped_campaigns_are_the_studies_and_each_step_parses_as_its_command():
    assert {"cto-rl-ablation", "cto-rl-campaign", "paper-pg", "paper-tpe"} <= set(shipped_campaigns())
    parser = build_parser()
    for name in shipped_campaigns():
        c = load_campaign(name)
        assert c.name == name and c.description and c.steps
        for step, argv in c.commands(parser, root=Path(".")):
            if step.kind in ("module", "script", "copy"):  # not bench commands: python -m / python / cp -a
                assert argv[:2] in (["python", "-m"], ["python", step.settings.get("script")], ["cp", "-a"]), argv
                continue
            args = build_parser().parse_args(argv)  # the command's own parser takes the step as it is
            assert args.command == step.kind == argv[0]
            if step.kind == "grid":
                grid = load_grid(args.grid)
                assert args.variant is None or grid.variant(args.variant).name == f"{grid.name}/{args.variant}"
            for key in ("out", "report_dir", "runs"):
                value = getattr(args, key, None)
                assert value is None or not str(value).startswith("/"), (name, step.name, key)


def test_the_ablation_campaign_runs_every_variant_of_its_grid_then_the_sweep():
    c = load_campaign("cto-rl-ablation")
    grid = load_grid("cto-rl-ablation")
    variants = [s.settings["variant"] for s in c.steps if s.group in ("train", "train-space")]
    assert sorted(variants) == sorted(grid.variants)  # each variant once, none invented
    assert [s.name for s in c.select("train")] == [f"train/{v}" for v in variants[:-1]]
    # the 1 M extensions: each copied 500k folder is continued by the grid at 1 M, then evaluated
    extended = [s.settings["variant"] for s in c.select("train-1M")]
    assert sorted(extended) == sorted(set(grid.variants) - {"ppo", "w0.50", "space.1M"})
    copies = {s.settings["out"]: s.settings["source"] for s in c.select("copy-1M")}
    assert {s.settings["out"]: s.settings["timesteps"] for s in c.select("train-1M")} == {
        f"results/cto-rl/ablation/{v}.1M": 1_000_000 for v in extended}
    assert copies == {f"results/cto-rl/ablation/{v}.1M": f"results/cto-rl/ablation/{v}" for v in extended}
    names = [s.name for s in c.steps]
    assert all(names.index(f"copy-1M/{v}") < names.index(f"train-1M/{v}") < names.index(f"evaluate-1M/{v}")
               for v in extended)
    ev = c.select("evaluate")[0].settings
    assert (ev["runs"], ev["sweep"], ev["episodes"]) == ("results/cto-rl/ablation", "height=0:0.4:0.05", 40)


def test_show_with_the_repository_root_prints_the_committed_commands_of_the_grid_header(capsys):
    assert main(["campaign", "show", "cto-rl-ablation", "--root", "."]) == 0
    commands = [shlex.split(line) for line in capsys.readouterr().out.splitlines() if not line.startswith("#")]
    assert len(commands) == 53 and [c[0] for c in commands].count("bench") == 23  # 15 grid, 8 evaluate
    assert commands[9] == shlex.split("python scripts/cto-rl/track.py --runs results/cto-rl --heights 0,0.1,0.2,0.3 "
                                      "--episodes 10 --out reports/cto-rl/ablation/track")
    assert shlex.split("cp -a results/cto-rl/ablation/rsi results/cto-rl/ablation/rsi.1M") in commands
    assert commands[2] == shlex.split("bench grid --grid cto-rl-ablation --variant rsi --workers 1 --out "
                                      "results/cto-rl/ablation/rsi --report-dir reports/cto-rl/ablation/rsi")
    assert commands[8] == shlex.split("bench evaluate --runs results/cto-rl/ablation --sweep height=0:0.4:0.05 "
                                      "--episodes 40 --workers 2 --report-dir reports/cto-rl/ablation/evaluate")


def test_list_names_each_shipped_campaign_with_its_step_count(capsys):
    assert main(["campaign", "list"]) == 0
    out = capsys.readouterr().out
    for name in shipped_campaigns():
        assert any(line.split()[:3] == [name, str(len(load_campaign(name).steps)), "steps"]
                   for line in out.splitlines()), name


@pytest.mark.parametrize("text, message", [
    ("steps:\n  - kind: train\n    grid: smoke\n", "step 1 has unknown kind 'train'; use one of grid, evaluate, report"),
    ("steps:\n  - grid: smoke\n", "step 1 has no kind; use one of grid, evaluate, report"),
    ("steps:\n  - kind: grid\n    grid: smoke\n", "step 'grid' (grid) needs 'out'; add it"),
    ("steps:\n  - kind: evaluate\n    runs: r\n", "step 'evaluate' (evaluate) needs 'report_dir'; add it"),
    ("description: x\n", "needs 'steps': a list of steps"),
    ("stpes: []\n", "has unknown key 'stpes'; its keys are description, name, steps"),
    (ONE + "    wrokers: 2\n", "campaign c, step 'train' has unknown setting 'wrokers' (its kind is grid); "
                                "bench grid's settings: grid, variant"),
    (ONE + "    force: true\n", "has setting 'force' (its kind is grid); rerun a step with "
                                 "`bench campaign run NAME --only STEP`"),
    (ONE + "    workers: two\n", "campaign c, step 'train': `bench grid --grid smoke --out root/results/s --workers "
                                  "two` does not parse (argument --workers: invalid int value: 'two')"),
    (ONE + "    timesteps: 0\n", "campaign c, step 'train': 'timesteps' in grid"),
    (ONE.replace("results/s", "/abs/s"), "'out' must be a path relative to the repository root"),
    (ABLATION, "grid cto-rl-ablation is a set of variants"),
    (ABLATION + "    variant: rsj\n", "has no variant 'rsj'; use one of ppo"),
    (ABLATION + "    variants: all\n", "'out' must contain {variant}"),
    (ONE + STEP, "has two steps named 'train'; give each step its own name"),
    ("steps:\n  - kind: grid\n    grid: smoek\n    out: o\n", "unknown grid 'smoek': did you mean smoke,"),
])
def test_a_bad_campaign_file_is_one_error_line_and_writes_nothing(tmp_path, capsys, text, message):
    path = _write(tmp_path, text)
    assert main(["campaign", "run", path, "--root", str(tmp_path / "root")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.splitlines()) == 1 and message in err.replace(str(tmp_path) + "/", "")
    assert not (tmp_path / "root").exists()


@pytest.mark.parametrize("argv, message", [
    (["campaign", "run", "cto-rl-ablaton"], "unknown campaign 'cto-rl-ablaton': did you mean cto-rl-ablation,"),
    (["campaign", "status", "paper-pg", "--root", "ROOT"], None),
    (["campaign", "run", "paper-pg", "--only", "trian"], "campaign paper-pg has no step 'trian'; did you mean train"),
    (["campaign", "run", "paper-pg", "--from", "nope"], "use one of train, report, summarize, train-tuned, report-tuned, compare"),
])
def test_unknown_campaigns_and_steps_are_named_with_the_closest_ones(tmp_path, capsys, argv, message):
    argv = [str(tmp_path / "root") if a == "ROOT" else a for a in argv]
    if message is None:  # status of a root never run: every step left, nothing written
        assert main(argv) == 0
        lines = capsys.readouterr().out.splitlines()
        assert [line.split()[:2] for line in lines] == [[s, "left"] for s in ("train", "report", "summarize",
                                                                              "train-tuned", "report-tuned",
                                                                              "compare")]
    else:
        assert main([*argv, "--root", str(tmp_path / "root")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "root").exists()


def test_a_step_that_fails_stops_the_campaign_and_is_not_recorded(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, "steps:\n  - kind: evaluate\n    runs: results/none\n    report_dir: reports/e\n"
                            "  - kind: report\n    runs: results/none\n    report_dir: reports/r\n")
    (tmp_path / "root/results/none").mkdir(parents=True)  # no run folder under runs: a UserError of evaluate
    assert main(["campaign", "run", path, "--root", "root", "--quiet"]) == 2
    assert capsys.readouterr().err == ("error: campaign c, step 'evaluate': no run folders (no manifest.json) under "
                                       "'root/results/none'; point runs at the folder `bench train --out` wrote\n")
    failed = tmp_path / "root/results/none/Pendulum-v1/ppo/seed0"  # only a failed run: evaluate exits 1
    failed.mkdir(parents=True)
    (failed / "manifest.json").write_text('{"schema": 1, "env": "Pendulum-v1", "algo": "ppo", "seed": 0, '
                                          '"status": "failed"}')
    assert main(["campaign", "run", path, "--root", "root", "--quiet"]) == 1
    captured = capsys.readouterr()
    assert captured.err.splitlines()[-1] == ("error: campaign c: step evaluate ended with exit status 1; fix what it "
                                             "says above and rerun `bench campaign run c` (finished steps are skipped)")
    assert "step report" not in captured.out and not (tmp_path / "root/campaign-c.json").exists()
    assert main(["campaign", "status", path, "--root", "root"]) == 0
    assert [line.split()[:2] for line in capsys.readouterr().out.splitlines()] == [["evaluate", "left"],
                                                                                   ["report", "left"]]


def test_a_campaign_file_that_is_not_yaml_is_one_line(tmp_path, capsys):
    assert main(["campaign", "show", _write(tmp_path, "steps: [\n")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: campaign file '{tmp_path}/c.yaml' is not valid YAML (") and len(err.splitlines()) == 1


@pytest.mark.parametrize("name", shipped_campaigns())
def test_a_shipped_campaign_at_the_repository_root_names_the_committed_study(name, monkeypatch):
    """With root `.`, every step's outputs are committed files, each grid step resolves to the cells its
    committed grid.json records, and each evaluate step's committed table holds the runs of the grid
    steps before it (and no others)."""
    from bench.campaign.run import outputs
    from bench.commands.campaign import step_parser
    from bench.commands.grid import resolve_grid
    from bench.config import canonical_preset

    monkeypatch.chdir(ROOT)
    parser, parse = step_parser(name)
    trained = []
    for step, argv in load_campaign(name).commands(parser, Path(".")):
        args = parse(step, argv)
        assert all(p.is_file() for p in outputs(step, args)), (step.name, outputs(step, args))
        if step.kind == "grid":
            grid, recorded = resolve_grid(args), read_json(Path(args.out) / "grid.json")["grid"]
            assert (list(grid.envs), list(grid.algos), list(grid.seeds), grid.timesteps, grid.preset) == (
                recorded["envs"], recorded["algos"], recorded["seeds"], recorded["timesteps"],
                canonical_preset(recorded["preset"]))  # a committed grid.json may name a preset by its old name
            trained.append(Path(args.out))
        if step.kind == "evaluate":
            run_dirs = pd.read_csv(Path(args.report_dir) / "episodes.csv")["run_dir"].unique()
            under = [t for t in trained if t.is_relative_to(args.runs)]  # what the step's runs folder holds
            owners = [[t for t in under if Path(r).is_relative_to(t)] for r in run_dirs]
            assert all(len(o) == 1 for o in owners) and {o[0] for o in owners} == set(under), step.name
