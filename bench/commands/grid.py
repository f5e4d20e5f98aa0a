"""``bench grid``: train and evaluate an env x algo x seed grid (the main job).

A grid is data (``bench/grids/<name>.yaml``, or any YAML file: see
:mod:`bench.grid.spec`); ``--envs/--algos/--seeds/--timesteps`` are a shorthand
for a one-off grid, or override a named grid's fields.  Each cell is an
ordinary ``bench train`` run folder evaluated in its own worker right after
training; the tables are built once at the end.  Rerunning the command skips
complete cells, resumes interrupted ones and retries failed ones.  Engines:
``local`` (one spawn process per cell, ``--workers`` at a time) and ``ray``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

ONE_OFF = ("envs", "algos", "seeds", "timesteps")


def add_parser(sub) -> argparse.ArgumentParser:
    from bench.commands.flags import add_flag, add_spec_flags

    p = sub.add_parser(
        "grid", help="train and evaluate an env x algo x seed grid (the main job)",
        description="Train every (env, algo, seed) of a grid into <out>/<env>/<algo>/seed<k>/, run its test "
                    "episodes, and print the aggregate table. Default grid: main (every algorithm on "
                    "Hopper-v5, 2 seeds x 20 000 steps); default out: runs/grid/<grid>/ under $BENCH_HOME or "
                    "the current folder. Rerun the same command to resume.")
    p.add_argument("--grid", default=None, metavar="NAME|FILE",
                   help="a shipped grid (bench list --grids: main, smoke, paper-cto-rl, paper-tpe, paper-pg, ...; "
                        "the old names seed000, seed001, seed002 still work, deprecated) or a grid YAML file")
    p.add_argument("--variant", default=None, metavar="NAME",
                   help="one variant of a grid file with variants (an ablation; each into its own --out)")
    p.add_argument("--envs", default=None, help="comma-separated env ids (a one-off grid, or override --grid's)")
    p.add_argument("--algos", default=None, help="comma-separated algorithms (override the grid's)")
    p.add_argument("--seeds", default=None, help="seeds, e.g. 0-4 (override the grid's)")
    # the flags of RunSpec fields (bench.config.RunSpec), each meaning the grid's setting for every cell
    add_spec_flags(p, ["timesteps", "preset", "backend", "overrides"],
                   defaults=dict.fromkeys(("timesteps", "preset", "backend")),
                   default_help={"backend": "default: the grid's"},
                   help={"timesteps": "budget per run for every cell (override the grid's)",
                         "preset": "hyperparameter preset (override the grid's; bench list names them)",
                         "overrides": "hyperparameter override applied to every algorithm that has the key"})
    p.add_argument("--episodes", type=int, default=None, help="test episodes per model (override the grid's)")
    add_spec_flags(p, ["eval_freq"], help={"eval_freq": "steps between evaluations (override the grid's)"})
    p.add_argument("--workers", type=int, default=2, help="local engine: cells trained at a time (default 2)")
    p.add_argument("--engine", choices=("local", "ray"), default="local",
                   help="local (default: spawn processes on this machine) or ray (a Ray cluster)")
    p.add_argument("--address", default=None,
                   help="--engine ray: the cluster, auto (default) or ray://HOST:10001 or HOST:6379")
    add_spec_flags(p, ["out"], help={"out": "run folders (default runs/grid/<grid>)"})
    add_flag(p, "--report-dir", type=Path, default=None, metavar="DIR", help="tables (default <out>/tables)")
    p.add_argument("--retries", type=int, default=1, help="retries of a failed cell in one session (default 1)")
    p.add_argument("--status", action="store_true", help="print done / running / failed / left cells and exit")
    p.add_argument("--tables", action="store_true",
                   help="write the tables (to --report-dir) of the cells complete so far and exit; trains "
                        "nothing, safe while the grid runs")
    add_spec_flags(p, ["resume", "force"],
                   help={"resume": "accepted for compatibility: the grid always resumes (complete cells are skipped)",
                         "force": "retrain every cell from scratch"})
    p.add_argument("--allow-dirty", action="store_true",
                   help="run from a tree with uncommitted changes (the grid manifest is marked dirty)")
    add_spec_flags(p, ["progress", "track", "tracking_uri"], help={"progress": "no progress and no per-cell lines"})
    p.set_defaults(func=run)
    return p


def resolve_grid(args):
    """The grid the arguments name: --grid (default main) with the one-off flags applied."""
    from bench.config import parse_set
    from bench.errors import UserError
    from bench.grid.pool import parse_seeds
    from bench.grid.spec import load_grid

    grid = load_grid(args.grid or "main")
    variant = getattr(args, "variant", None)  # callers of resolve_grid may build args without it
    if variant is not None:
        grid = grid.variant(variant)
    elif grid.variants:
        raise UserError(f"grid {grid.name} is a set of variants ({', '.join(grid.variants)}); pass --variant NAME, "
                        f"each variant into its own --out")
    changes = {}
    if args.envs is not None:
        changes["envs"] = _names_once(args.envs, "--envs", "get_env", "id")
    if args.algos is not None:
        changes["algos"] = _names_once(args.algos, "--algos", "get_algo", "name")
        changes.update(_narrowed_overrides(grid, changes["algos"]))
    if args.seeds is not None:
        changes["seeds"] = tuple(parse_seeds(args.seeds, unique=True))
    if args.set:
        _check_set(parse_set(args.set), changes.get("algos", grid.algos))
    if args.timesteps is not None:
        changes.update(timesteps=args.timesteps, budgets={})
    if args.preset is not None:
        changes["preset"] = args.preset
    if getattr(args, "backend", None) is not None:  # callers of resolve_grid may build args without it
        changes["backend"] = args.backend
    if args.set:
        changes["overrides"] = {**changes.get("overrides", grid.overrides), **parse_set(args.set)}
    if args.episodes is not None:
        changes["test_episodes"] = args.episodes
    if args.eval_freq is not None:
        changes["eval_freq"] = args.eval_freq
    if args.grid is None and any(getattr(args, k) is not None for k in ONE_OFF):
        changes["name"] = "custom"  # a one-off grid: its own default folder, never main's
    return grid.with_changes(**changes) if changes else grid


def _narrowed_overrides(grid, names) -> dict:
    """A grid file's overrides kept for the algorithms ``--algos`` selects: the file was checked
    against all of its algorithms, so a key (or an ``algo_overrides`` entry) of an algorithm left out
    is dropped, not an error (``--algos ppo`` runs a grid's baseline cells first)."""
    from bench.config import algo_schema
    from bench.registry import get_algo

    algos = {get_algo(n).name for n in names}
    return {"overrides": {k: v for k, v in grid.overrides.items() if any(k in algo_schema(a) for a in algos)},
            "algo_overrides": {a: v for a, v in grid.algo_overrides.items() if a in algos}}


def _names_once(text: str, flag: str, lookup: str, attr: str) -> tuple[str, ...]:
    """Comma-separated names, each once (checked on the registry's canonical names)."""
    from bench import registry
    from bench.errors import UserError

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    canonical = [getattr(getattr(registry, lookup)(n), attr) for n in names]
    twice = sorted({n for n in canonical if canonical.count(n) > 1})
    if twice:
        raise UserError(f"{flag} names {twice[0]} more than once ('{text}'); name each once")
    return names


def _check_set(overrides: dict, algos) -> None:
    """``--set`` values checked as ``--set`` (the grid's own overrides are checked as the grid file's)."""
    from bench.config import algo_schema, validate
    from bench.registry import get_algo

    for algo in algos:
        name = get_algo(algo).name
        validate(name, {k: v for k, v in overrides.items() if k in algo_schema(name)}, "--set")


def recorded_grid(out: Path, asked, explicit: bool):
    """``--status`` / ``--tables`` on a folder: the grid its grid.json records.  Without an explicit
    grid (no --grid or one-off flags) that recorded grid is used; with one that names other cells,
    one error line (the folder holds another grid)."""
    from bench.config import canonical_preset
    from bench.errors import UserError
    from bench.grid.spec import KEYS, from_dict
    from bench.grid.state import GRID_MANIFEST, read_grid_manifest

    gm = read_grid_manifest(out)
    if gm is None or not isinstance(gm.get("grid"), dict):
        return asked
    d = gm["grid"]
    try:
        recorded = from_dict({k: v for k, v in d.items() if k in KEYS}, name=str(d.get("name") or "grid"),
                             source=str(d.get("source") or ""))
    except UserError as exc:
        raise UserError(f"the grid recorded in {out / GRID_MANIFEST} no longer loads ({exc}); pass the grid "
                        f"with --grid") from None
    if not explicit:
        return recorded
    same = ("envs", "algos", "seeds", "timesteps", "budgets", "preset", "backend", "overrides", "algo_overrides",
            "smoke_overrides", "eval", "test_episodes")
    # a preset by its old name (bench.config.PRESET_ALIASES) is the same preset: results/seed002/grid.json
    # records seed002, the grid file paper-pg says paper-pg
    a, r = ({**g.to_dict(), "preset": canonical_preset(g.preset)} for g in (asked, recorded))
    differ = [k for k in same if a[k] != r[k]]
    if differ:
        raise UserError(f"'{out}' holds grid {recorded.name} ({GRID_MANIFEST}), whose {differ[0]} differ from "
                        f"the grid asked for ({r[differ[0]]!r}, not {a[differ[0]]!r}); drop --grid and the "
                        f"one-off flags to use the recorded grid, or pass the --out of the grid you mean")
    return asked


def _explicit(args) -> bool:
    return args.grid is not None or any(getattr(args, k, None) is not None for k in
                                         (*ONE_OFF, "preset", "backend", "episodes", "eval_freq")) or bool(args.set)


def run(args) -> int:
    from bench.errors import UserError
    from bench.grid.run import run_grid, status_lines
    from bench.io import output_root

    if args.resume and args.force:
        raise UserError("--resume and --force exclude each other: the grid resumes by default, --force retrains")
    grid = resolve_grid(args)
    out = args.out if args.out is not None else output_root() / "grid" / grid.name
    if args.status and args.tables:
        raise UserError("--status and --tables exclude each other: --status lists the cells, --tables writes "
                        "the tables of the complete ones")
    if args.status or args.tables:
        grid = recorded_grid(out, grid, _explicit(args))
    if args.status:
        print("\n".join(status_lines(grid, out)))
        return 0
    report = args.report_dir if args.report_dir is not None else out / "tables"
    if args.tables:
        from bench.grid.run import interim_tables

        return interim_tables(grid, out, report)
    return run_grid(grid, out, report, workers=args.workers, retries=args.retries, engine=args.engine,
                    address=args.address, force=args.force, allow_dirty=args.allow_dirty, quiet=args.quiet,
                    track={"track": args.track, "tracking_uri": args.tracking_uri} if args.track or args.tracking_uri
                    else None)
