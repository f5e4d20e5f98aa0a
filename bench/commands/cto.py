"""``bench cto``: curricular trajectory optimisation (CMA-ES) -> reference-trajectory buffer.

Heavy imports (MuJoCo, cmaes, matplotlib) happen inside :func:`run`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """\
Solve M block heights in order, 0 .. --max-height (0.05 m apart by default), with CMA-ES over
open-loop keyframes (bench/cto/trajectory.py), each stage warm-started from the previous best;
then, with the same total number of evaluations, vanilla CMA-ES on the hardest height alone.
Writes <out>/curricular/ and <out>/vanilla/ (buffer.npz + buffer.json, history.csv,
manifest.json, stage checkpoints) and <out>/comparison.{csv,md}, curves.png. A rerun with the
same settings resumes after the last finished stage.
"""


def add_parser(subparsers) -> None:
    from bench.commands.flags import add_flag

    p = subparsers.add_parser("cto", help="curricular trajectory optimisation (CMA-ES) and its trajectory buffer",
                              description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", required=True, help="hurdle | jump_up (jumpup accepted)")
    p.add_argument("--stages", type=int, default=9, help="curriculum stages M (default 9)")
    p.add_argument("--max-height", type=float, default=0.4, help="hardest block height, m (default 0.4)")
    p.add_argument("--x", type=float, default=0.0, help="block position x during optimisation (default 0)")
    p.add_argument("--iterations", type=int, default=100, help="max CMA-ES generations per stage (default 100)")
    p.add_argument("--extra-iterations", type=int, default=15,
                   help="generations a stage keeps going after its first success (default 15)")
    p.add_argument("--popsize", type=int, default=24, help="CMA-ES population (default 24)")
    p.add_argument("--sigma0", type=float, default=0.4, help="initial step size from standing (default 0.4)")
    p.add_argument("--sigma-warm", type=float, default=0.25, help="step size of warm-started stages (default 0.25)")
    p.add_argument("--horizon-steps", type=int, default=120, help="control steps per trajectory (default 120 = 3.6 s)")
    p.add_argument("--knot-steps", type=int, default=5, help="control steps between keyframes (default 5)")
    p.add_argument("--workers", type=int, default=2, help="mujoco.rollout threads (results do not depend on it)")
    p.add_argument("--quiet", action="store_true", help="no progress lines (one per stage and every few generations)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env-version", default="v0", choices=("v0", "v1"),
                   help="env version: v0 (paper 000's, the committed buffers) or v1 (5 ms physics); default v0")
    p.add_argument("--out", type=Path, default=None, help="run folder (default $BENCH_HOME/cto/<task>, or runs/cto/<task>)")
    add_flag(p, "--report-dir", type=Path, default=None, metavar="DIR",
             help="also write the table/curves/strip to this folder (e.g. reports/cto)")
    p.add_argument("--no-vanilla", action="store_true", help="skip the vanilla baseline")
    p.add_argument("--report-only", action="store_true", help="only rebuild table, curves (and --strip) from <out>")
    p.add_argument("--strip", action="store_true",
                   help="render a picture strip of the hardest solved stage (needs MUJOCO_GL=egl or osmesa)")
    p.add_argument("--summarize", type=Path, nargs="+", default=None, metavar="RUN_DIR",
                   help="write <report-dir>/seeds.{csv,md} (default $BENCH_HOME/cto or runs/cto; hardest-height results per seed) from finished run "
                        "folders (any task), then exit")
    p.add_argument("--replay", type=Path, default=None, metavar="BUFFER",
                   help="validate a buffer (folder or buffer.npz) of --task, replay every stage through "
                        "env.step and compare with the stored states and success, then exit (1 on mismatch)")
    p.add_argument("--measure", action="store_true",
                   help="measure bench cto's evaluation rate vs raw mujoco.rollout on the same model, then exit")
    v2 = p.add_argument_group("CTO v2: robust references (issue 28; bench/cto/robust.py)")
    v2.add_argument("--gait", default="symmetric",
                    help="symmetric (v0) | phase (+1 parameter: the left legs' delay, in knots)")
    v2.add_argument("--perturbations", type=int, default=0, metavar="K",
                    help="robust objective: mean over K perturbed starts (fresh each generation); writes a schema-2 buffer "
                         "(default 0 = v0's nominal objective)")
    v2.add_argument("--joint-noise", type=float, default=0.02, help="joint-angle perturbation U[+-rad] (default 0.02)")
    v2.add_argument("--speed-noise", type=float, default=0.3,
                    help="forward-velocity perturbation U[+-m/s] (default 0.3)")
    v2.add_argument("--target", type=float, default=0.8,
                    help="success rate that counts as a stage success: on the K starts for a candidate to be "
                         "measured on the selection starts, and there for the early stop (default 0.8)")
    v2.add_argument("--val-trials", type=int, default=32, help="fresh perturbed starts measured per stage (default 32)")
    v2.add_argument("--select-trials", type=int, default=24,
                    help="fixed perturbed starts that pick the stored solution per stage (default 24)")
    v2.add_argument("--init", default=None, metavar="BUFFER",
                    help="start stage k from this buffer's stage-k keyframes with --sigma-warm (e.g. the v0 buffer)")
    v2.add_argument("--starts", default=None, metavar="HARVEST",
                    help="running starts harvested from a policy (python -m bench.cto.harvest) instead of perturbed "
                         "standing starts; stage 0 starts from keyframes fitted to the policy's actions (bench/cto/running.py)")
    v2.add_argument("--start-base", default="fit", choices=("fit", "policy"),
                    help="with --starts: keyframes fitted to the policy's actions (fit, default) or added to the "
                         "nominal start's own policy actions (policy)")
    v2.add_argument("--robustness", type=Path, default=None, metavar="BUFFER",
                    help="perturbation table of a buffer (schema 1 or 2): per stage the success rate of its "
                         "stored actions from --trials perturbed starts; writes <report-dir>/<task>_robustness.{csv,md,json}")
    v2.add_argument("--trials", type=int, default=50, help="perturbed starts per stage for --robustness (default 50)")
    p.set_defaults(func=run)


V2_DEFAULTS = {"env_version": "v0", "gait": "symmetric", "perturbations": 0, "joint_noise": 0.02,
               "speed_noise": 0.3, "target": 0.8, "val_trials": 32, "select_trials": 24, "init": None,
               "starts": None, "start_base": "fit"}


def _task(name: str) -> str:
    from bench.errors import UserError

    t = {"jumpup": "jump_up", "jump_up": "jump_up", "jump-up": "jump_up", "hurdle": "hurdle"}.get(name.lower())
    if t is None:
        raise UserError(f"--task must be hurdle or jump_up (jumpup), got '{name}'")
    return t


def run(args) -> int:
    import json

    from bench.cto.optimize import CTOConfig
    from bench.errors import UserError
    from bench.io import ensure_writable_dir, output_root

    cfg = CTOConfig(task=_task(args.task), stages=args.stages, max_height=args.max_height, x=args.x,
                    iterations=args.iterations, extra_iterations=args.extra_iterations, popsize=args.popsize,
                    sigma0=args.sigma0, sigma_warm=args.sigma_warm, horizon_steps=args.horizon_steps,
                    knot_steps=args.knot_steps, seed=args.seed, workers=args.workers,
                    **{k: getattr(args, k, d) for k, d in V2_DEFAULTS.items()})
    cfg.validate()
    if getattr(args, "robustness", None):
        from bench.cto.report_robust import write_robustness

        if args.trials < 1:
            raise UserError(f"--trials must be >= 1, got {args.trials}")
        print(write_robustness(args.robustness, cfg, args.trials, args.report_dir).read_text())
        return 0
    out = args.out or output_root() / "cto" / cfg.task
    if args.report_dir is not None:
        ensure_writable_dir(args.report_dir, "--report-dir")
    if args.measure and args.out:
        ensure_writable_dir(args.out)
    if args.summarize:
        from bench.cto.report import write_seeds_summary
        from bench.errors import UserError

        for d in args.summarize:
            if not (d / "vanilla" / "manifest.json").exists():
                raise UserError(f"{d} has no finished curricular and vanilla runs; pass folders written by `bench cto`")
        print(write_seeds_summary(args.summarize, args.report_dir or output_root() / "cto").read_text())
        return 0
    if args.replay:
        return _replay(args.replay, cfg.task)
    if args.measure:
        from bench.cto.measure import measure_rate
        from bench.io import atomic_write_json

        r = measure_rate(cfg)
        print(json.dumps(r, indent=2))
        if args.out:
            atomic_write_json(Path(args.out) / "rate.json", r)
        return 0
    if not args.report_only:
        from bench.cto.run import run_task

        run_task(cfg, out, vanilla=not args.no_vanilla, log=(lambda _msg: None) if args.quiet else print)
    if args.report_only or args.report_dir:
        from bench.cto.report import write_comparison
        from bench.errors import UserError

        if not (out / "vanilla" / "manifest.json").exists() or not (out / "curricular" / "manifest.json").exists():
            raise UserError(f"{out} has no finished curricular and vanilla runs; run `bench cto --task {cfg.task}` first")
        write_comparison(out, args.report_dir, task=cfg.task)
    if args.strip:
        from bench.cto.report import write_strip

        print(f"strip: {write_strip(out, args.report_dir, task=cfg.task)}")
    return 0


def _replay(path: Path, task: str) -> int:
    from bench.cto.buffer import load_buffer

    buf = load_buffer(path, task=task)
    env = buf.make_env()
    ok = True
    print(f"{buf.task} buffer {path}: {len(buf)} stages")
    for k in range(len(buf)):
        rep = buf.replay(k, env=env)
        st = buf.manifest["stages"][k]
        good = rep["states_match"] and rep["is_success"] == bool(st["is_success"])
        ok &= good
        print(f"stage {k} h {st['height']:.2f}: stored success {st['is_success']}, replayed success "
              f"{rep['is_success']}, states identical {rep['states_match']}"
              f"{'' if good else '  MISMATCH (largest qpos difference %.3g)' % rep['max_state_error']}")
    env.close()
    if not ok and buf.version_note():
        print(buf.version_note())
    return 0 if ok else 1
