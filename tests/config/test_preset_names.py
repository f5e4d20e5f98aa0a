"""The presets' names (issue 29): ``paper-tpe`` and ``paper-pg``, their old names ``seed001`` and
``seed002`` kept as aliases (``bench.config.presets.ALIASES``) so that every committed manifest still
resolves to the hyperparameters it recorded."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from bench.cli import main
from bench.config import (PRESET_ALIASES, PRESET_DIR, available_presets, load_preset, resolve_hyperparams,
                          resolve_with_sources)
from bench.errors import UserError
from bench.runfolder import changed_hyperparams

ROOT = Path(__file__).resolve().parents[2]


def _pairs(preset: str) -> list[tuple[str, str]]:
    """Every (algo, env) pair the preset file has lines for."""
    return sorted((algo, env) for env, block in (load_preset(preset).get("envs") or {}).items() for algo in block)


def _committed_manifests() -> list[dict]:
    found = []
    for path in sorted((ROOT / "results").rglob("manifest.json")):
        m = json.loads(path.read_text())
        if m.get("preset") in PRESET_ALIASES and "checkpoints" not in path.parts:
            found.append(m)
    return found


def test_the_presets_go_by_their_new_names_and_each_old_name_is_an_alias_of_one():
    assert PRESET_ALIASES == {"seed001": "paper-tpe", "seed002": "paper-pg"}
    assert available_presets() == ["paper-pg", "paper-tpe", "sb3", "tuned"]  # no old name among them
    for old, new in PRESET_ALIASES.items():
        assert load_preset(old) is load_preset(new)  # the one file, read once
        # the old file is a comment-only pointer (committed reports link to it) naming the new one
        text = (PRESET_DIR / f"{old}.yaml").read_text()
        assert yaml.safe_load(text) is None and f"{new}.yaml" in text


@pytest.mark.parametrize("old, new", sorted(PRESET_ALIASES.items()))
def test_an_old_preset_name_resolves_exactly_as_its_new_name_for_every_pair(old, new):
    pairs = _pairs(new)
    assert len(pairs) >= 4
    for algo, env in pairs:
        assert resolve_hyperparams(algo, env, old) == resolve_hyperparams(algo, env, new), (algo, env)
        sources = resolve_with_sources(algo, env, old)
        assert sources == resolve_with_sources(algo, env, new)
        assert f"{new}.yaml envs.{env}.{algo}" in {where for _v, where in sources.values()}  # the file it read


def test_every_committed_manifest_with_an_old_preset_resolves_to_the_hyperparameters_it_recorded():
    manifests = _committed_manifests()
    assert {m["preset"] for m in manifests} == set(PRESET_ALIASES)  # results/seed001*, results/seed002
    assert len(manifests) >= 60
    for m in manifests:
        hp_file = ROOT / m["hyperparams_file"] if m.get("hyperparams_file") else None  # a tune final run's best.yaml
        old = resolve_hyperparams(m["algo"], m["env"], m["preset"], hp_file, m.get("overrides"))
        new = resolve_hyperparams(m["algo"], m["env"], PRESET_ALIASES[m["preset"]], hp_file, m.get("overrides"))
        assert old == new, (m["env"], m["algo"], m["seed"])
        assert changed_hyperparams(m["hyperparams"], new) == [], (m["env"], m["algo"], m["seed"])


@pytest.mark.parametrize("name", ["paper-tpe", "seed001"])
def test_train_takes_either_name_and_its_manifest_records_the_name_given(name, tmp_path, capsys):
    argv = ["train", "--env", "BipedalWalker-v3", "--algo", "a2c", "--preset", name, "--timesteps", "16",
            "--eval-freq", "0", "--quiet", "--set", "n_steps=8", "--out", str(tmp_path)]
    assert main(argv) == 0
    m = json.loads((tmp_path / "BipedalWalker-v3" / "a2c" / "seed0" / "manifest.json").read_text())
    assert m["preset"] == name and m["status"] == "complete"
    assert m["hyperparams"]["learning_rate"] == 5.64e-4 and m["hyperparams"]["gamma"] == 0.96685  # Table 1
    assert m["hyperparams_sources"]["learning_rate"] == "paper-tpe.yaml envs.BipedalWalker-v3.a2c"
    assert changed_hyperparams(m["hyperparams"], resolve_hyperparams("a2c", "BipedalWalker-v3", "paper-tpe",
                                                                     overrides={"n_steps": 8})) == []


def test_an_unknown_preset_lists_the_new_names_and_suggests_the_new_name_of_an_old_one(tmp_path, capsys):
    with pytest.raises(UserError, match=r"^unknown preset 'seed01': did you mean 'paper-tpe'\? choose one of "
                                        r"paper-pg, paper-tpe, sb3, tuned$"):
        load_preset("seed01")
    for argv in (["train", "--env", "BipedalWalker-v3", "--algo", "a2c", "--timesteps", "16"],
                 ["grid", "--grid", "smoke", "--status"]):
        assert main([*argv, "--preset", "paper-tp", "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err == ("error: unknown preset 'paper-tp': did you mean 'paper-tpe'? choose one of "
                       "paper-pg, paper-tpe, sb3, tuned\n")
        assert not (tmp_path / "o").exists()


def test_a_preset_without_the_pair_names_the_preset_as_given():
    for name in ("seed001", "paper-tpe"):
        with pytest.raises(UserError, match=f"^preset '{name}' has no hyperparameters for algo 'ppo' on "
                                            f"'Hopper-v5' \\(it covers a2c/BipedalWalker-v3, "):
            resolve_hyperparams("ppo", "Hopper-v5", preset=name)


def test_bench_list_shows_the_new_names_and_the_old_ones_as_aliases(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    presets = out[out.index("Presets"):].splitlines()[1:]
    assert [ln.split()[0] for ln in presets[:-1]] == available_presets()
    assert presets[-1] == "  old names, still accepted: seed001 = paper-tpe, seed002 = paper-pg"
    assert "paper 001 Table 1, TPE optimum on BipedalWalker-v3" in out
