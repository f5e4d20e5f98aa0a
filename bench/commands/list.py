"""``bench list``: the registered environments and algorithms, with their defaults; ``--grids``
and ``--spaces``: the shipped grids (``bench grid NAME``) and search spaces (``bench tune``)."""

from __future__ import annotations

import argparse


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("list", help="list environments, algorithms and presets with their defaults",
                       description="List the registered environments and algorithms with each one's defaults.")
    p.add_argument("--algo", help="show the resolved default hyperparameters of this algorithm")
    p.add_argument("--env", default=None, help="with --algo: for this environment (default: every env)")
    p.add_argument("--preset", default="tuned", help="preset to resolve with --algo (default: tuned)")
    p.add_argument("--grids", action="store_true",
                   help="list the shipped grids (bench grid NAME): cells, steps, preset, description")
    p.add_argument("--spaces", action="store_true",
                   help="list the shipped search spaces (bench tune --space NAME) and the algorithms using them")
    p.set_defaults(func=run)
    return p


def list_grids() -> None:
    """One line per shipped grid; a grid that no longer validates shows its error instead."""
    from bench.errors import UserError
    from bench.grid.spec import ALIASES, load_grid, shipped_grids

    print("Grids (bench grid NAME; cells = envs x algos x seeds):")
    names = shipped_grids()
    width = max(map(len, names), default=10)
    grids = {}
    for name in names:
        try:
            grids[name] = load_grid(name)
        except UserError as exc:
            grids[name] = exc
    preset_width = max((len(g.preset) for g in grids.values() if not isinstance(g, UserError)), default=8)
    for name, g in grids.items():
        if isinstance(g, UserError):
            print(f"  {name:<{width}} invalid: {g}")
            continue
        cells = len(g.envs) * len(g.algos) * len(g.seeds)
        print(f"  {name:<{width}} {cells:>3} cells {g.total_steps():>12,} steps  preset {g.preset:<{preset_width}} "
              f"{g.description}")
        print(f"  {'':<{width}} envs {', '.join(g.envs)}; algos {', '.join(g.algos)}; seeds {len(g.seeds)}")
        if g.variants:  # an ablation: each variant its own grid (bench grid --variant NAME)
            print(f"  {'':<{width}} variants (--variant NAME, each into its own --out): {', '.join(g.variants)}")
    print("Old names, still accepted (deprecated): " + _pairs(ALIASES))


def _pairs(aliases: dict[str, str]) -> str:
    return ", ".join(f"{old} = {new}" for old, new in aliases.items())


def list_spaces() -> None:
    """One line per packaged search space: its algorithm, parameters and the registry entries
    whose default space it is (``AlgoEntry.search_space``)."""
    import yaml

    from bench.registry import ALGOS
    from bench.tune.space import packaged_spaces, space_aliases, space_resource

    print("Search spaces (bench tune --algo A uses A's default; --space NAME layers another):")
    width = max(map(len, packaged_spaces()), default=12)
    for name in packaged_spaces():
        data = yaml.safe_load(space_resource(name).read_text()) or {}
        users = [a.name for a in ALGOS.values() if a.space_name == name]
        role = f"default of {', '.join(users)}" if users else ("replaces" if data.get("replace") else "layers over")
        if not users:
            role += f" {data.get('algo')}'s default"
        print(f"  {name:<{width}} {role}: {', '.join(data.get('space') or {})}")
    print("Old names, still accepted: " + _pairs(space_aliases()))


def run(args) -> int:
    from bench.config import PRESET_ALIASES, available_presets, load_preset, resolve_hyperparams, resolve_with_sources
    from bench.errors import UserError
    from bench.registry import ALGOS, ENVS, get_algo, get_env

    if args.grids or args.spaces:
        if args.algo or args.env:
            raise UserError("bench list --grids/--spaces lists shipped files; pass them without --algo/--env")
        if args.grids:
            list_grids()
        if args.spaces:
            list_spaces()
        return 0
    load_preset(args.preset)  # an unknown preset is an error, not a line per env
    if args.algo:
        algo = get_algo(args.algo)
        envs = [get_env(args.env)] if args.env else list(ENVS.values())
        for env in envs:
            try:
                algo.check_env(env)
                resolve_hyperparams(algo.name, env.id, args.preset)  # incl. the algorithm's own checks
                hp = resolve_with_sources(algo.name, env.id, args.preset)
            except UserError as exc:  # preset without this pair, or an env the algo does not run on
                print(f"{algo.name} on {env.id}: {exc}")
                continue
            print(f"{algo.name} on {env.id} (preset {args.preset}; each value with where it comes from):")
            width = max(len(f"{k}: {v}") for k, (v, _w) in hp.items())
            for k, (v, where) in hp.items():
                print(f"  {f'{k}: {v}':<{width}}  [{where}]")
        return 0

    print("Environments (eval every N steps x K episodes; sweepable task parameters):")
    for e in ENVS.values():
        params = f"  params: {', '.join(e.task_params)}" if e.task_params else ""
        print(f"  {e.id:<18} {e.family:<8} eval {e.eval_freq:>6} x {e.eval_episodes:<3} {e.description}{params}")
    print("  (any other registered Gymnasium id works by name too)")
    from bench.config import algo_schema

    print("\nAlgorithms (class defaults; the tuned preset per env: `bench list --algo NAME --env ENV`):")
    for a in ALGOS.values():
        schema = algo_schema(a.name)
        keys = [k for k in ("learning_rate", "gamma", "gae_lambda", "n_steps", "batch_size", "ent_coef", "tau",
                            "vf_iters") if k in schema]
        defaults = ", ".join(f"{k}={schema[k][1]}" for k in keys)
        print(f"  {a.name:<8} {a.kind:<10} {a.class_path:<24} {a.description}")
        print(f"         {defaults}")
    print("\nPresets (bench train --preset NAME):")
    width = max(map(len, available_presets()))
    for name in available_presets():
        print(f"  {name:<{width}} {load_preset(name).get('description', '')}")
    print("  old names, still accepted: " + _pairs(PRESET_ALIASES))
    return 0
