"""The CTO-RL campaign and ablation as grid files (issue 29: campaigns as data, replacing
scripts/cto-rl/campaign.sh, ablation.sh, ablation_seed0.sh and extend_1M.sh), and grid variants.

Each grid file's cells (env, algo, seed, budget, overrides, evaluation interval) are checked against
the calls the shell scripts made, written out here, and against the grid.json of every committed
folder the file says it reproduces (results/cto-rl/campaign/, results/cto-rl/ablation/<variant>/),
whose manifests' hyperparameters the file must resolve to again."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.cli import main
from bench.errors import UserError
from bench.grid.spec import load_grid

ROOT = Path(__file__).resolve().parents[2]
V1 = {"imitation": "v1"}  # the committed runs predate imitation v2 (a manifest without the key is v1)
JUMP = "LaikagoJumpUp-v0"
WIDE = {"k_pose": 0.5, "k_vel": 0.01, "k_ee": 4.0, "k_root_pose": 2.0, "k_root_vel": 0.2}


def _cells(grid) -> list[tuple]:
    return [(s.env, s.algo, s.seed, s.timesteps, s.overrides, s.eval_freq, s.eval_episodes, s.preset)
            for s in grid.specs("out")]


def _recorded(folder: Path) -> dict:
    return json.loads((folder / "grid.json").read_text())["grid"]


def _recorded_cells(d: dict) -> list[tuple]:
    """The cells a committed grid.json records, as `bench grid` expanded them (env > algo > seed)."""
    return [(e, a, s, d["timesteps"], dict(d["overrides"]), d["eval"]["freq"], d["eval"]["episodes"], d["preset"])
            for e in d["envs"] for a in d["algos"] for s in d["seeds"]]


def test_the_campaign_grid_is_campaign_sh_at_the_committed_budget():
    """campaign.sh: `bench grid --grid seed000 --seeds S --timesteps T --eval-freq 100000` for S in 0, 1,
    0-2, run with T=1000000 (reports/cto-rl/README.md); the grid trains the union, env > algo > seed."""
    grid = load_grid("cto-rl-campaign")
    expected = [(e, a, s, 1_000_000, V1 if a == "cto-rl" else {}, 100_000, None, "tuned")
                for e in ("LaikagoJumpUp-v0", "LaikagoHurdle-v0") for a in ("cto-rl", "ppo") for s in (0, 1, 2)]
    assert _cells(grid) == expected and grid.test_episodes == 10
    assert grid.with_changes(seeds=(1,)).specs("o")[0].seed == 1  # the seed-by-seed calls of its header


def test_the_campaign_grid_reproduces_the_committed_campaign():
    folder = ROOT / "results/cto-rl/campaign"
    recorded = _recorded(folder)
    assert [c[:4] + c[5:] for c in _cells(load_grid("cto-rl-campaign"))] == [
        c[:4] + c[5:] for c in _recorded_cells(recorded)]
    assert recorded["overrides"] == {} and recorded["test_episodes"] == 10


# ablation_seed0.sh: one `bench grid --grid seed000 --envs LaikagoJumpUp-v0 --algos <algo> --seeds 0
# --timesteps 500000 --eval-freq 50000 --workers 1 --out $ROOT/<name> [--set ...]` per variant; and the
# space clock run written out in reports/cto-rl/README.md (1 M steps, --eval-freq 100000, --set clock=space)
SCRIPT_VARIANTS = {
    "ppo": ("ppo", {}), "w0.50": ("cto-rl", {"w_imi": 0.5}), "w0.00": ("cto-rl", {"w_imi": 0.0}),
    "w0.25": ("cto-rl", {"w_imi": 0.25}), "w0.75": ("cto-rl", {"w_imi": 0.75}), "rsi": ("cto-rl", {"rsi": True}),
    "residual": ("cto-rl", {"residual": True}), "wide": ("cto-rl", WIDE),
}


def test_the_ablation_grid_is_ablation_seed0_sh_variant_by_variant():
    grid = load_grid("cto-rl-ablation")
    assert list(grid.variants) == [*SCRIPT_VARIANTS, "space.1M"]
    for name, (algo, sets) in SCRIPT_VARIANTS.items():
        v = grid.variant(name)
        assert v.name == f"cto-rl-ablation/{name}"
        assert _cells(v) == [(JUMP, algo, 0, 500_000, {**sets, **(V1 if algo == "cto-rl" else {})}, 50_000, None,
                              "tuned")], name
    assert _cells(grid.variant("space.1M")) == [(JUMP, "cto-rl", 0, 1_000_000, {"clock": "space", **V1}, 100_000,
                                                 None, "tuned")]
    # ablation.sh, the larger version: seeds 0-1 of every w_imi / rsi / residual variant
    assert [c[2] for c in _cells(grid.variant("rsi").with_changes(seeds=(0, 1)))] == [0, 1]


def test_the_ablation_grid_reproduces_every_committed_variant_folder():
    """Every results/cto-rl/ablation/<variant>/ is a variant's cells; <variant>.1M (extend_1M.sh) is
    the same variant at --timesteps 1000000 (space.1M: its own variant)."""
    grid = load_grid("cto-rl-ablation")
    folders = sorted(p for p in (ROOT / "results/cto-rl/ablation").iterdir() if (p / "grid.json").is_file())
    assert {f.name for f in folders} == {*SCRIPT_VARIANTS, "space.1M",
                                         *(f"{v}.1M" for v in ("w0.00", "w0.25", "w0.75", "rsi", "residual", "wide"))}
    for folder in folders:
        recorded = _recorded(folder)
        name = folder.name[:-3] if folder.name[:-3] in SCRIPT_VARIANTS and folder.name.endswith(".1M") else folder.name
        v = grid.variant(name)
        if name != folder.name:  # extended to 1 M
            v = v.with_changes(timesteps=1_000_000)
        cells = [(e, a, s, t, {k: x for k, x in o.items() if k != "imitation"}, *rest)
                 for e, a, s, t, o, *rest in _cells(v)]
        assert cells == _recorded_cells(recorded), folder.name
        assert v.test_episodes == recorded["test_episodes"], folder.name


def test_the_grids_resolve_the_committed_manifests_hyperparameters():
    """Every hyperparameter a committed cell's manifest records is what its grid resolves today
    (rsi / rsi_prob null: the version's default, v1's off / 0.9), so the files name the same runs."""
    from bench.config import resolve_hyperparams
    from bench.runfolder import RunFolder, find_runs

    null_is = {"rsi": False, "rsi_prob": 0.9}
    checked = 0
    for root in [ROOT / "results/cto-rl/campaign", *sorted((ROOT / "results/cto-rl/ablation").glob("*/"))]:
        for rd in find_runs(root):
            m = RunFolder(rd).read_manifest()
            cto = m["algo"] == "cto-rl"
            hp = resolve_hyperparams(m["algo"], m["env"], m["preset"], None, {**m["overrides"], **(V1 if cto else {})})
            hp = {k: (null_is[k] if cto and v is None and k in null_is else v) for k, v in hp.items()}
            assert {k: hp.get(k) for k in m["hyperparams"]} == m["hyperparams"], rd
            checked += 1
    assert checked == 12 + 15


# ------------------------------------------------------------------ variants
def _write(tmp_path, text):
    path = tmp_path / "g.yaml"
    path.write_text(text)
    return path


BASE = "envs: [Pendulum-v1]\nalgos: [ppo]\nseeds: [0]\ntimesteps: 256\n"


def test_a_variants_keys_replace_the_grids(tmp_path):
    g = load_grid(_write(tmp_path, BASE + "overrides: {gamma: 0.9}\nvariants:\n  a: {overrides: {gae_lambda: 0.9}}\n"
                                          "  b: {algos: [sac], timesteps: 128, seeds: 1-2}\n"))
    assert list(g.variants) == ["a", "b"]
    assert [s.overrides for s in g.variant("a").specs("o")] == [{"gae_lambda": 0.9}]  # replaced, not merged
    b = g.variant("b")
    assert (b.name, b.algos, b.seeds, b.timesteps) == ("g/b", ("sac",), (1, 2), 128)
    assert "variants" not in b.to_dict() and b.variants == {}
    with pytest.raises(UserError, match=r"^grid '.*g.yaml' has no variant 'c'; use one of a, b$"):
        g.variant("c")


@pytest.mark.parametrize("variants, message", [
    ("variants: [a, b]\n", "'variants' in grid '.*' must map each variant's name to a mapping of grid keys"),
    ("variants:\n  a: {nosuch: 1}\n", r"^variant 'a': unknown key 'nosuch' in grid"),
    ("variants:\n  a: {overrides: {gamma: 2.0}}\n", r"^variant 'a': .*gamma"),
    ("variants:\n  a: {variants: {b: {}}}\n", "variant 'a' in grid .* has its own 'variants'; variants do not nest"),
])
def test_a_bad_variant_is_one_line_when_the_file_loads(tmp_path, variants, message):
    with pytest.raises(UserError, match=message) as exc:
        load_grid(_write(tmp_path, BASE + variants))
    assert "\n" not in str(exc.value)


def test_bench_grid_runs_a_grid_with_variants_only_through_one(tmp_path, capsys):
    path = _write(tmp_path, BASE + "variants:\n  a: {seeds: [3]}\n")
    out = tmp_path / "runs"
    assert main(["grid", "--grid", str(path), "--status", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: grid g is a set of variants (a); pass --variant NAME, each variant into its own --out"
    assert not out.exists()
    assert main(["grid", "--grid", str(path), "--variant", "a", "--status", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "grid g/a in runs (not started)" and "Pendulum-v1 ppo seed3" in lines[1]
    assert main(["grid", "--grid", str(path), "--variant", "x", "--status", "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().endswith("has no variant 'x'; use one of a")


def test_bench_list_grids_names_a_grids_variants(capsys):
    assert main(["list", "--grids"]) == 0
    lines = capsys.readouterr().out.splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.split()[:1] == ["cto-rl-ablation"])
    assert lines[at + 2].split() == ["variants", "(--variant", "NAME,", "each", "into", "its", "own", "--out):",
                                     "ppo,", "w0.50,", "w0.00,", "w0.25,", "w0.75,", "rsi,", "residual,", "wide,",
                                     "space.1M"]
    camp = next(i for i, ln in enumerate(lines) if ln.split()[:1] == ["cto-rl-campaign"])
    assert lines[camp + 2].split()[0] == "cto-rl-v2-campaign"  # a grid without variants: no such line
