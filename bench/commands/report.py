"""``bench report``: Markdown + HTML report with rliable statistics from run folders."""

from __future__ import annotations

import argparse

HELP = "figures and statistics (rliable) from run folders and an episodes table"

DESCRIPTION = """\
Write a Markdown report (report.md) and a self-contained HTML page (report.html,
figures embedded) from whatever run folders exist under --runs, listing the
missing, broken and incomplete runs instead of failing on them.

Sections: runs and problems; learning curves per environment (IQM over seeds,
95% bootstrap band); per-run scores and their normalisation (random = 0,
reference = 1, bench/data/reference_scores.yaml); aggregate median, IQM, mean
and optimality gap with 95% stratified-bootstrap intervals (rliable);
performance profiles; probability of improvement for each pair of algorithms;
test-episode statistics and success rate by task parameter (Wilson intervals)
when an episodes table is available.

Files under --report-dir: report.md, report.html, figures/*.png and *.svg,
tables/*.csv (tidy) and tables/*.md.
"""


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("report", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    from bench.commands.flags import add_flag
    from bench.config import default_results
    from bench.io import output_root

    p.add_argument("--runs", default=None, metavar="DIR",
                   help="folder of run folders <env>/<algo>/seed<k>/ written by `bench train` "
                        f"(default: {default_results()}, where bench train writes)")
    add_flag(p, "--report-dir", default=None, metavar="DIR",
             help=f"output folder (default: {output_root() / 'reports'})")
    add_flag(p, "--episodes-table", default=None, metavar="FILE",
             help="episodes.csv from `bench evaluate`: per-run scores become the mean test-episode return, "
                  "and success rates by task parameter are drawn. Default: <runs>/episodes.csv, else "
                  "<runs>/../reports/episodes.csv, else bench evaluate's default output "
                  f"{output_root() / 'reports' / 'episodes.csv'} when it holds episodes of runs under "
                  "--runs, else none (scores = mean return of each run's last evaluation). The console "
                  "says which scores were used")
    add_flag(p, "--no-episodes-table", action="store_true",
             help="ignore any episodes table; score runs by their last evaluation")
    p.add_argument("--reps", type=int, default=50000, metavar="R",
                   help="bootstrap repetitions for the aggregate metrics (default: 50000)")
    p.add_argument("--fast-reps", type=int, default=2000, metavar="R",
                   help="bootstrap repetitions for probability of improvement, performance profiles and "
                        "learning-curve bands, capped at --reps (default: 2000, as rliable's README)")
    add_flag(p, "--bootstrap-seed", type=int, default=0, help="seed of the bootstrap (default: 0)")
    p.add_argument("--references", default=None, metavar="YAML",
                   help="reference scores for normalisation (default: bench/data/reference_scores.yaml)")
    p.add_argument("--curve-stat", choices=("iqm", "mean"), default="iqm",
                   help="across-seed statistic of the learning curves (default: iqm)")
    p.add_argument("--include-incomplete", action="store_true",
                   help="also use runs whose manifest status is 'running' (listed as such)")
    p.add_argument("--videos", action="store_true",
                   help="record the missing clips (per env and algorithm, the median seed's first test episode; "
                        "`bench record`) into <out>/videos/ and embed them; without it, clips already in the run "
                        "folders (<run>/videos/) are still shown")
    p.add_argument("--quiet", action="store_true", help="no progress lines (one per computed stage otherwise)")
    p.add_argument("--synthetic", action="store_true", help=argparse.SUPPRESS)  # perf: see bench/report/perf.py
    p.set_defaults(func=run)


#: the stages compute_report times (the progress total; a report without episodes skips some)
REPORT_STAGES = ("load", "curves", "scores", "aggregate_metrics", "performance_profiles",
                 "probability_of_improvement", "episodes")


def run(args) -> int:
    from pathlib import Path

    if getattr(args, "synthetic", False):
        from bench.report.perf import main as perf_main

        # synthetic data goes to a temporary folder unless --report-dir is given explicitly
        return perf_main(["--reps", str(args.reps), "--fast-reps", str(args.fast_reps)]
                         + (["--out", args.report_dir] if args.report_dir else []))

    from bench.report.build import compute_report
    from bench.report.render import write_report

    from bench.config import default_results
    from bench.io import output_root

    episodes = False if args.no_episodes_table else args.episodes_table
    runs = Path(args.runs) if args.runs is not None else default_results()
    if episodes is not False:
        recover_episode_tables(runs, episodes)
    out = Path(args.report_dir) if args.report_dir else output_root() / "reports"
    _check_not_held(out)  # another writer of --out: stop now, not after computing the report
    from bench.progress import Progress

    with Progress(total=len(REPORT_STAGES), unit="stages", quiet=args.quiet) as progress:
        rep = compute_report(runs, episodes=episodes, references=args.references, reps=args.reps,
                             fast_reps=args.fast_reps, seed=args.bootstrap_seed, curve_stat=args.curve_stat,
                             include_incomplete=args.include_incomplete,
                             on_stage=lambda name, secs: progress.finish(f"report: {name} in {secs:.1f} s"))
    rep.settings["videos"] = args.videos
    print(rep.score_source)
    written = _write_staged(rep, out, write_report)
    n_prob = len(rep.tables["problems"])
    print(f"wrote {written['report'][0]} and {written['report'][1]} "
          f"({len(written['figures'])} figure files, {len(written['tables'])} tables); "
          f"{len(rep.tables['runs'])} runs used, {n_prob} missing/broken listed; "
          f"{rep.timings['total_compute'] + rep.timings['write']:.1f} s")
    return 0


def recover_episode_tables(runs, episodes) -> None:
    """Finish an interrupted ``bench evaluate`` swap in the folder(s) the episodes table may come
    from (``--episodes-table``' folder, or each default candidate's) before the report reads it, under
    that folder's lock: a half-swapped set would pair new episodes with old tables."""
    from pathlib import Path

    from bench.lock import FOLDER_LOCK, exclusive
    from bench.report.data import episode_candidates
    from bench.tables import recover, staging_folders

    paths = [Path(episodes)] if episodes else episode_candidates(runs)
    for folder in dict.fromkeys(p.parent for p in paths):
        if staging_folders(folder):
            with exclusive(folder / FOLDER_LOCK, str(folder)):
                for staging in recover(folder):
                    print(f"finished the interrupted table swap {staging.name} in {folder}/ before reading it")


def _check_not_held(out) -> None:
    from bench.lock import FOLDER_LOCK, exclusive

    if (out / FOLDER_LOCK).exists():
        with exclusive(out / FOLDER_LOCK, str(out)):
            pass


def _write_staged(rep, out, write_report) -> dict:
    """The report's files (report.md, report.html, figures/, tables/, videos/) written into a staging
    folder and swapped into ``out`` as one set (:func:`bench.tables.staged`), under ``out``'s lock."""
    from bench.lock import FOLDER_LOCK, exclusive
    from bench.tables import staged

    with exclusive(out / FOLDER_LOCK, str(out)), staged(out, kind="report") as staging:
        written = write_report(rep, staging)
    return {kind: [out / p.relative_to(staging) for p in paths] for kind, paths in written.items()}
