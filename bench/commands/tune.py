"""``bench tune``: Optuna TPE studies per (algorithm, environment).

Heavy imports (Optuna, torch, SB3, matplotlib) happen inside :func:`run`.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from bench.errors import UserError

DESCRIPTION = """\
Tune an algorithm's hyperparameters on an environment with Optuna's multivariate TPE.

Objective: at every periodic evaluation (deterministic policy, --eval-episodes episodes,
the same start states each time) each seed's score is its mean episode return; the seeds
are aggregated (--aggregate mean: mean over seeds; iqm: IQM of all episodes of all seeds);
the value reported to Optuna (and used for pruning) is the mean of that aggregate over the
last --objective-window evaluations (default 3). The trial's objective is the last such
value: the mean of the last 3 evaluations at the end of training, never one noisy
evaluation. The step-0 evaluation (untrained policy) is not reported. See studies/README.md.

--trials N is the study's total target (COMPLETE + PRUNED trials): rerunning the same
command continues the study; a larger N extends it. Storage: a journal file
(<output root>/studies/bench.journal; output root = $BENCH_HOME or ./runs) by default, or
any Optuna RDB URL (postgresql://user@host:port/db). Every trial trains exactly
--timesteps steps (--eval-freq must divide it: the evaluation at the budget ends training).

A study's report goes to <report-dir>/<study>/ only. Per-env Tables 1 and 2 are written
only by `bench tune --tables --env ENV [--storage S] [--out DIR]`, from every study of
ENV in that storage.
"""


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("tune", help="Optuna TPE hyperparameter study (distributed via PostgreSQL)",
                              description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    from bench.commands.flags import add_spec_flags

    # the flags of RunSpec fields (bench.config.RunSpec), each meaning that setting of every trial's runs
    add_spec_flags(p, ["algo", "env"], defaults={"algo": None, "env": None},
                   help={"algo": "algorithm (see `bench list`)", "env": "environment id"})
    p.add_argument("--trials", type=int, help="total number of COMPLETE+PRUNED trials the study should hold")
    add_spec_flags(p, ["timesteps"], defaults={"timesteps": None},
                   help={"timesteps": "training steps per trial (per seed)"})
    p.add_argument("--storage", default=None,
                   help="journal file path, or an RDB URL such as postgresql://user@127.0.0.1:5432/db "
                        "(default: <output root>/studies/bench.journal)")
    p.add_argument("--study-name", default=None, help="study name (default: <algo>-<env>)")
    p.add_argument("--workers", type=int, default=1,
                   help="worker processes on this machine (1 torch thread each); also the "
                   "final test's seeds trained at a time")
    p.add_argument("--pruner", default="median", choices=["median", "halving", "none"],
                   help="median: MedianPruner(5 start-up trials, no pruning before 1/4 of the budget); "
                        "halving: SuccessiveHalvingPruner(min resource 1/9 of the budget, factor 3)")
    add_spec_flags(p, ["seed"], help={"seed": "first training seed of every trial; also seeds the sampler"})
    p.add_argument("--seeds-per-trial", type=int, default=1,
                   help="seeds trained per trial, in lockstep, each in its own process; their aggregate is "
                        "reported at each evaluation")
    p.add_argument("--aggregate", default="mean", choices=["mean", "iqm"], help="how seeds are aggregated")
    p.add_argument("--objective-window", type=int, default=3,
                   help="the objective averages this many last evaluations (default 3)")
    add_spec_flags(p, ["preset", "eval_freq", "eval_episodes"],
                   help={"preset": "hyperparameter preset under the sampled values (bench list names them)",
                         "eval_freq": "steps between evaluations; must divide {timesteps} (default: timesteps / 10)",
                         "eval_episodes": "episodes per evaluation (default: the env's)"})
    p.add_argument("--space", type=Path, default=None,
                   help="YAML search space (a file, or a packaged space by name such as paper-tpe_ppo, old name seed001_ppo; bench list --spaces) layered over the algorithm's studies/<search_space>.yaml (replace: true to start empty)")
    add_spec_flags(p, ["overrides", "out"], help={
        "overrides": "fix a hyperparameter in every trial (removes it from the space); repeatable",
        "out": "run folders go to <out>/<env>/<algo>/tune-<study>/trial<N>/seed<k> (default: <output root>/results); "
               "with --tables: the tables' folder (default: <output root>/tune/<env>)"})
    p.add_argument("--report-dir", type=Path, default=None,
                   help="a study's report goes to <report-dir>/<study>/ (default: <output root>/tune)")
    p.add_argument("--report-only", action="store_true",
                   help="write the reports (of --study-name, or of every study on --env) without tuning")
    p.add_argument("--tables", action="store_true",
                   help="write --env's Tables 1 and 2 from every study of that env in --storage into --out")
    p.add_argument("--final-test", action="store_true",
                   help="after tuning, retrain the best configuration on fresh seeds and test it (Table 2); "
                        "a rerun reuses complete final runs and resumes interrupted ones")
    p.add_argument("--final-seeds", type=int, default=3,
                   help="fresh seeds of the final test, after the tuning seeds (default 3)")
    p.add_argument("--final-timesteps", type=int, default=None, help="budget of the final retraining "
                   "(default: --timesteps)")
    p.add_argument("--test-episodes", type=int, default=10, help="test episodes of the final test (default 10)")
    p.add_argument("--heartbeat", type=int, default=30,
                   help="RDB storage: seconds between trial heartbeats; a trial is failed and retried "
                        "after 4 missed heartbeats (default 30)")
    p.add_argument("--keep-checkpoints", action="store_true", help="keep trials' checkpoints/ folders")
    add_spec_flags(p, ["progress", "backend", "track", "tracking_uri"],
                   help={"progress": "no line per finished trial"})
    p.set_defaults(func=run)


def default_eval_freq(timesteps: int) -> int:
    """A tenth of the budget, or the divisor of the budget nearest to it (every trial must be
    evaluated exactly at the budget); UserError when no divisor lies within 2x of a tenth."""
    target = timesteps / 10
    best = timesteps
    for d in range(1, math.isqrt(timesteps) + 1):
        if timesteps % d == 0:
            for c in (d, timesteps // d):
                if (abs(c - target), c) < (abs(best - target), best):
                    best = c
    if timesteps >= 10 and not target / 2 <= best <= 2 * target:
        raise UserError(f"--timesteps {timesteps} has no divisor near a tenth of it for the evaluations; "
                        f"pass --eval-freq dividing it, or a round --timesteps")
    return best


def _settings(args, space):
    from bench.config import default_results, resolve_hyperparams
    from bench.registry import get_algo, get_env
    from bench.tune.objective import TuneSettings

    algo = get_algo(args.algo).name
    env = get_env(args.env).id
    eval_freq = args.eval_freq if args.eval_freq is not None else default_eval_freq(args.timesteps)
    if eval_freq <= 0 or eval_freq > args.timesteps:
        raise UserError(f"--eval-freq must be in 1..--timesteps ({args.timesteps}) so trials have evaluations "
                        f"to report, got {eval_freq}")
    if args.timesteps % eval_freq:
        raise UserError(f"--eval-freq {eval_freq} does not divide --timesteps {args.timesteps}, so trials would "
                        f"not all stop at the budget; pass an --eval-freq dividing it (e.g. "
                        f"{default_eval_freq(args.timesteps)})")
    base = resolve_hyperparams(algo, env, args.preset)
    return TuneSettings(algo=algo, env=env, timesteps=args.timesteps,
                        seeds=list(range(args.seed, args.seed + args.seeds_per_trial)), out=args.out or default_results(),
                        study_name=args.study_name or f"{algo}-{env}", preset=args.preset, eval_freq=eval_freq,
                        eval_episodes=args.eval_episodes, aggregate=args.aggregate, window=args.objective_window,
                        keep_checkpoints=args.keep_checkpoints, base_hp=base, track=args.track,
                        tracking_uri=args.tracking_uri, backend=args.backend)


def _check_numbers(args) -> None:
    for flag, value, lo in [("--trials", args.trials, 1), ("--timesteps", args.timesteps, 1),
                            ("--workers", args.workers, 1), ("--seeds-per-trial", args.seeds_per_trial, 1),
                            ("--objective-window", args.objective_window, 1), ("--test-episodes", args.test_episodes, 1),
                            ("--heartbeat", args.heartbeat, 1), ("--final-seeds", args.final_seeds, 1)]:
        if value is None:
            raise UserError(f"{flag} is required (e.g. bench tune --algo ppo --env Hopper-v5 --trials 20 "
                            f"--timesteps 100000)")
        if value < lo:
            raise UserError(f"{flag} must be >= {lo}, got {value}")
    if args.seed < 0:
        raise UserError(f"--seed must be >= 0, got {args.seed}")
    if args.eval_episodes is not None and args.eval_episodes < 1:
        raise UserError(f"--eval-episodes must be >= 1, got {args.eval_episodes}")


def _space(args, algo: str):
    from bench.config import parse_set, resolve_hyperparams
    from bench.tune.space import load_space, midpoint

    space = load_space(algo, args.space)
    fixed = parse_set(args.set)
    for key in fixed:
        space.params.pop(key, None)
    space.fixed.update(fixed)
    if not space.params:
        raise UserError("every parameter of the search space is fixed by --set; leave at least one to tune")
    # unknown keys / bad types in the space fail now, before any worker starts
    base = resolve_hyperparams(algo, args.env, args.preset)
    point = resolve_hyperparams(algo, args.env, args.preset, None, midpoint(space, base))
    if args.backend != "sb3":  # what the backend's class lacks (bench.backend), whatever a trial samples
        from bench.backend import check_hyperparams
        from bench.registry import get_algo

        check_hyperparams(get_algo(algo), point, args.backend, {k: "the search space" for k in space.params},
                          varied=space.params)
    return space


def _check_outputs(*folders: tuple[Path, str]) -> None:
    """UserError naming the flag of any output folder that cannot be written (each is created)."""
    from bench.io import ensure_writable_dir

    for folder, flag in folders:
        ensure_writable_dir(folder, flag)


def report_dir(args) -> Path:
    from bench.io import output_root

    return args.report_dir if args.report_dir is not None else output_root() / "tune"


def _studies(storage, url: str | None, env: str | None = None, study_name: str | None = None) -> list:
    import optuna

    summaries = optuna.get_all_study_summaries(storage, include_best_trial=False)
    chosen = [s for s in summaries if (study_name and s.study_name == study_name)
              or (not study_name and s.user_attrs.get("env") == env)]
    if not chosen:
        from bench.tune.storage import describe

        raise UserError(f"no study {'named ' + repr(study_name) if study_name else 'for env ' + repr(env)} in "
                        f"{describe(url)}; run bench tune first or pass --storage")
    return [optuna.load_study(study_name=s.study_name, storage=storage) for s in chosen]


def report(args, env: str | None, study_name: str | None) -> list[Path]:
    """Each chosen study's report into <report-dir>/<study>/ (nothing else)."""
    from bench.tune.report import write_study_report
    from bench.tune.storage import open_storage

    storage = open_storage(args.storage, args.heartbeat)
    written: list[Path] = []
    for study in _studies(storage, args.storage, env, study_name):
        written += write_study_report(study, report_dir(args) / study.study_name)
    return written


def tables(args) -> int:
    """``--tables``: Tables 1 and 2 of --env from every study of it in --storage."""
    from bench.io import output_root
    from bench.paths import shown_path
    from bench.registry import get_env
    from bench.tune.report import write_env_tables
    from bench.tune.storage import describe, open_storage

    if not args.env:
        raise UserError("--tables needs --env ENV (e.g. bench tune --tables --env Hopper-v5 --storage URL)")
    env = get_env(args.env).id
    folder = args.out if args.out is not None else output_root() / "tune" / env
    _check_outputs((folder, "--out"))
    storage = open_storage(args.storage, args.heartbeat)
    studies = _studies(storage, args.storage, env)
    written = write_env_tables(studies, env, folder, describe(args.storage, shown_path))
    print(f"tables of {env} from {len(studies)} stud{'y' if len(studies) == 1 else 'ies'} "
          f"({', '.join(s.study_name for s in studies)}): {len(written)} files under {folder}")
    return 0


def run(args) -> int:
    import time
    import warnings

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    from bench.track import check_tracking
    from bench.tune.storage import describe
    from bench.tune.study import counts, open_study, run_workers

    if args.tables:
        return tables(args)
    if args.report_only:
        if not (args.study_name or args.env) and not args.algo:
            raise UserError("--report-only needs --study-name NAME or --env ENV")
        name = args.study_name or (f"{args.algo}-{args.env}" if args.algo and args.env else None)
        if name is None and args.env:
            from bench.registry import get_env

            args.env = get_env(args.env).id
        _check_outputs((report_dir(args), "--report-dir"))
        written = report(args, args.env, name)
        print(f"wrote {len(written)} files under {report_dir(args)}")
        return 0
    if not args.algo or not args.env:
        raise UserError("--algo and --env are required (e.g. bench tune --algo ppo --env Hopper-v5 "
                        "--trials 20 --timesteps 100000)")
    _check_numbers(args)
    from bench.backend import check_backend
    from bench.registry import get_algo

    check_backend(args.backend, get_algo(args.algo))
    space = _space(args, get_algo(args.algo).name)
    settings = _settings(args, space)
    _check_outputs((settings.out, "--out"), (report_dir(args), "--report-dir"))  # before the study is touched
    check_tracking(settings.spec(settings.seeds[0], {}))  # --track: the store opened before any worker
    study = open_study(args.storage, settings.study_name, settings, space, heartbeat_s=args.heartbeat,
                       flag=lambda name: "--" + name.replace("_", "-"))  # a study's settings are tune's flags
    c = counts(study)
    print(f"study {settings.study_name} in {describe(args.storage)}: {c['COMPLETE']} complete, "
          f"{c['PRUNED']} pruned, {c['FAIL']} failed, {c['RUNNING']} running; target {args.trials}")
    t0 = time.perf_counter()
    done = run_workers(args.workers, url=args.storage, settings=settings, space=space, n_trials=args.trials,
                       pruner_name=args.pruner, seed=args.seed, heartbeat_s=args.heartbeat, quiet=args.quiet)
    wall = time.perf_counter() - t0
    c = counts(study)
    print(f"this run: {done.get('COMPLETE', 0)} complete, {done.get('PRUNED', 0)} pruned, "
          f"{done.get('FAIL', 0)} failed in {wall:.1f} s; study: {c['COMPLETE']} complete, {c['PRUNED']} pruned, "
          f"{c['FAIL']} failed")
    folder = report_dir(args) / settings.study_name
    from bench.tune.report import best_trial, write_study_report

    best = best_trial(study)
    if best is not None:
        write_study_report(study, folder)  # best.yaml first: the final test trains from it
        print(f"best: trial {best.number} objective {best.value:.4g}; hyperparameters -> {folder / 'best.yaml'}")
    else:
        print("no trial completed yet: no best.yaml")
    if args.final_test:
        if best is None:
            raise UserError("--final-test needs at least one complete trial; run more --trials")
        from bench.tune.final import describe_final, final_test, fresh_seeds

        final_test(study, folder / "best.yaml", settings.out, args.final_timesteps or args.timesteps,
                   fresh_seeds(settings.seeds, args.final_seeds), args.test_episodes, folder, workers=args.workers)
        from bench.tune.final import FINAL_ATTR

        print(f"final test: {describe_final(best.value, study.user_attrs[FINAL_ATTR])}")
    written = write_study_report(study, folder)
    print(f"report: {len(written)} files under {folder}")
    return 0
