"""``bench cto --robustness BUFFER --trials N``: the perturbation table of a CTO buffer.

Per stage, the success rate of replaying the stored open-loop actions from N starts perturbed by
U[+-joint_noise] rad on every joint and U[+-speed_noise] m/s on the forward velocity
(:func:`bench.cto.robust.robustness_table`; the draws are fresh, seeded ``[seed, stage]``, not
the optimiser's), with a Wilson 95 % interval; for a schema-2 buffer also the rates the
optimiser stored. Writes ``<reports>/<task>_robustness.{csv,md,json}``.
"""

from __future__ import annotations

from pathlib import Path

TABLE_TARGET = 0.8  # issue 28's "test first": >= 80 % success per stage


def robustness_markdown(df, meta: dict) -> str:
    lines = [f"# Perturbation table: {meta['task']} ({meta['buffer']}, schema {meta['schema']}, {meta['env_id']})",
             "",
             f"Replay of each stage's stored open-loop actions from {meta['trials']} starts with joints "
             f"+ U[+-{meta['joint_noise_rad']:g}] rad and forward velocity + U[+-{meta['speed_noise_m_s']:g}] m/s "
             f"(seed {meta['seed']}); target >= {meta['target']:.0%} per stage.",
             "",
             "| stage | height (m) | nominal success | successes / trials | rate | 95 % interval | >= target |"
             + (" stored: rate on its selection starts | stored: rate on its validation starts |" if "stored_rate_opt" in df else ""),
             "|---|---|---|---|---|---|---|" + ("---|---|" if "stored_rate_opt" in df else "")]
    for r in df.itertuples():
        row = (f"| {r.stage} | {r.height:.2f} | {'yes' if r.nominal_success else 'no'} | {r.successes} / {r.trials} "
               f"| {r.success_rate:.2f} | {r.lower:.2f}-{r.upper:.2f} | {'yes' if r.meets_target else 'no'} |")
        if "stored_rate_opt" in df:
            row += f" {r.stored_rate_opt:.2f} | {r.stored_rate_val:.2f} |"
        lines.append(row)
    lines += ["", f"Stages at target: {int(df.meets_target.sum())} / {len(df)}; "
              f"lowest rate {df.success_rate.min():.2f} (stage {int(df.success_rate.idxmin())})."]
    return "\n".join(lines) + "\n"


def write_robustness(buffer_path: Path, cfg, trials: int, reports: Path | None) -> Path:
    import time

    from bench.cto.buffer import load_buffer
    from bench.cto.robust import robustness_table
    from bench.io import atomic_write_csv, atomic_write_json, atomic_write_text, ensure_writable_dir, output_root
    from bench.provenance import command_line, git_commit, now_iso, package_versions
    from bench.report.metrics import wilson_interval

    buf = load_buffer(buffer_path, task=cfg.task)  # one-line UserError before anything is written
    reports = Path(reports) if reports is not None else output_root() / "cto-v2"
    ensure_writable_dir(reports, "report_dir")
    t0 = time.time()
    df = robustness_table(buf, trials, seed=cfg.seed, joint_noise=cfg.joint_noise, speed_noise=cfg.speed_noise,
                          workers=cfg.workers)
    lo, hi = wilson_interval(df.successes.to_numpy(), df.trials.to_numpy())
    df["lower"], df["upper"] = lo, hi
    df["meets_target"] = df.success_rate >= TABLE_TARGET - 1e-12
    if buf.schema == 2:
        df["stored_rate_opt"] = buf.arrays["robust_rate"]
        df["stored_rate_val"] = buf.arrays["val_rate"]
    meta = {"task": buf.task, "buffer": Path(buffer_path).as_posix(), "schema": buf.schema, "env_id": buf.env_id,
            "trials": trials, "joint_noise_rad": cfg.joint_noise, "speed_noise_m_s": cfg.speed_noise,
            "seed": cfg.seed, "target": TABLE_TARGET, "wall_s": round(time.time() - t0, 1),
            "stages_at_target": int(df.meets_target.sum()), "stages": len(df),
            "recorded_mujoco": buf.recorded_mujoco, "versions": package_versions(), "git_commit": git_commit(),
            "measured": now_iso(), "command": command_line()}
    stem = reports / f"{buf.task}_robustness"
    atomic_write_csv(stem.with_suffix(".csv"), df)
    atomic_write_json(stem.with_suffix(".json"), meta)
    md = stem.with_suffix(".md")
    atomic_write_text(md, robustness_markdown(df, meta))
    return md
