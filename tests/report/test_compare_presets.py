"""scripts/compare_presets.py: a seed's own preset against `tuned`, over the seeds both campaigns have."""

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "compare_presets.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("compare_presets", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def write_scores(report: Path, rows):
    (report / "tables").mkdir(parents=True)
    pd.DataFrame(rows, columns=["env", "algo", "seed", "score", "mean_length", "mean_distance"]).to_csv(
        report / "tables" / "scores.csv", index=False)


def test_seed001_table_keeps_common_seeds_and_names_the_base_preset(script, tmp_path):
    base, tuned = tmp_path / "base", tmp_path / "tuned"
    env = "BipedalWalker-v3"
    # base: seeds 0-2 of ppo, 0-1 of sac; tuned: ppo seeds 0-3 (seed 3 has no partner), sac 0-1
    write_scores(base, [(env, "ppo", s, 100.0 + s, 1600, 20.0) for s in range(3)]
                 + [(env, "sac", s, 300.0 + s, 1000, 60.0) for s in range(2)])
    write_scores(tuned, [(env, "ppo", s, 200.0 + s, 1200, 40.0) for s in range(3)] + [(env, "ppo", 3, -1e6, 1, 0.0)]
                 + [(env, "sac", s, 250.0 + s, 1100, 50.0) for s in range(2)])
    out = tmp_path / "compare.md"
    assert script.main(["--seed", "001", "--base", str(base), "--tuned", str(tuned), "--out", str(out)]) == 0

    table = script.compare(script.load(base, "seed001"), script.load(tuned, "tuned"), "seed001", reps=200)
    ppo = table.set_index("algo").loc["ppo"]
    assert ppo.seeds == 3  # tuned seed 3 is left out, so its -1e6 never reaches the mean
    assert ppo.base == pytest.approx(101.0) and ppo.tuned == pytest.approx(201.0)
    assert ppo["diff"] == pytest.approx(100.0)
    assert ppo.p == pytest.approx(1.0) and ppo.verdict == "holds"
    sac = table.set_index("algo").loc["sac"]
    assert sac.seeds == 2 and sac.p == pytest.approx(0.0) and sac.verdict == "reversed"

    text = out.read_text()
    assert text.startswith("# Preset `tuned` against preset `seed001`, same seeds")
    assert f"`python scripts/compare_presets.py --seed 001 --base {base} --tuned {tuned} --out {out}`" in text
    assert "| seed001 mean [95% CI] | tuned mean [95% CI] | tuned - seed001 | P(tuned > seed001)" in text
    assert f"| {env} | ppo | 3 | 101.0 [100.0, 102.0] | 201.0 [200.0, 202.0] | +100.0 | 1.00 [1.00, 1.00] | holds " \
           "| 1600 / 1200 | 20.0 / 40.0 |" in text
    assert "seed002" not in text
    assert "With 2 seeds per side the bootstrap intervals are unreliable" in text


def test_env_without_distance_shows_na_not_nan(script, tmp_path):
    base, tuned = tmp_path / "base", tmp_path / "tuned"
    env = "BipedalWalker-v3"  # its runs record no forward distance
    write_scores(base, [(env, "td3", s, 300.0 + s, 800, float("nan")) for s in range(3)])
    write_scores(tuned, [(env, "td3", s, -50.0 + s, 1600, float("nan")) for s in range(3)])
    out = tmp_path / "compare.md"
    assert script.main(["--seed", "001", "--base", str(base), "--tuned", str(tuned), "--out", str(out)]) == 0
    row = next(line for line in out.read_text().splitlines() if line.startswith(f"| {env} | td3 |"))
    assert row.endswith("| 0.00 [0.00, 0.00] | reversed | 800 / 1600 | n/a / n/a |")
    assert "nan" not in row


def test_missing_report_is_one_line_and_writes_nothing(script, tmp_path):
    base = tmp_path / "base"
    write_scores(base, [("Hopper-v5", "ppo", 0, 1.0, 10, 0.1)])
    out = tmp_path / "compare.md"
    with pytest.raises(SystemExit) as e:
        script.main(["--seed", "002", "--base", str(base), "--tuned", str(tmp_path / "nope"), "--out", str(out)])
    msg = str(e.value)
    assert msg.startswith("error: ") and "nope/tables/scores.csv not found" in msg and "bench report" in msg
    assert "\n" not in msg and not out.exists()
