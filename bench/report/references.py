"""Reference scores for normalisation: random policy = 0, a named public return = 1.

The numbers and their sources live in ``bench/data/reference_scores.yaml``.
"""

from __future__ import annotations

import re
from pathlib import Path

from bench.errors import UserError

DEFAULT_PATH = Path(__file__).resolve().parent.parent / "data" / "reference_scores.yaml"
COLUMNS = ("env", "random", "reference", "reference_source", "random_note", "matched")


def load_references(path: str | Path | None = None) -> dict[str, dict]:
    """``{env_id: {random, reference, reference_source, random_note}}`` from the YAML file."""
    import yaml

    path = Path(path) if path is not None else DEFAULT_PATH
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise UserError(f"reference scores file {path} does not exist; pass references a YAML like "
                        "bench/data/reference_scores.yaml", settings=["references"]) from None
    except (OSError, yaml.YAMLError) as exc:
        raise UserError(f"reference scores file {path} is unreadable ({type(exc).__name__}); fix its YAML") from None
    envs = (data or {}).get("envs") if isinstance(data, dict) else None
    if not isinstance(envs, dict):
        raise UserError(f"reference scores file {path} has no 'envs:' mapping; see bench/data/reference_scores.yaml")
    out = {}
    for env, row in envs.items():
        try:
            random, reference = float(row["random"]), float(row["reference"])
        except (TypeError, KeyError, ValueError):
            raise UserError(f"reference scores file {path}: {env} needs numeric 'random' and 'reference'") from None
        if random == reference:
            raise UserError(f"reference scores file {path}: {env} has reference == random; normalisation undefined")
        out[str(env)] = dict(random=random, reference=reference,
                             reference_source=str(row.get("reference_source", "")),
                             random_note=str(row.get("random_note", "")))
    return out


def _base(env_id: str) -> str:
    return re.sub(r"-v\d+$", "", env_id)


def lookup(references: dict[str, dict], env_id: str) -> tuple[dict | None, str | None]:
    """The reference row for ``env_id`` and the id it was found under (exact, then without -vN)."""
    if env_id in references:
        return references[env_id], env_id
    for key, row in references.items():
        if _base(key) == _base(env_id):
            return row, key
    return None, None


def reference_table(references: dict[str, dict], envs):
    """Tidy table of the references applied to ``envs`` (``matched``: the YAML key used, or empty)."""
    import pandas as pd

    rows = []
    for env in envs:
        row, key = lookup(references, env)
        if row is None:
            rows.append(dict(env=env, random=float("nan"), reference=float("nan"),
                             reference_source="(none: left out of aggregates)", random_note="", matched=""))
        else:
            rows.append(dict(env=env, **row, matched=key))
    return pd.DataFrame(rows, columns=list(COLUMNS))
