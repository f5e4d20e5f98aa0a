"""Where studies live: an Optuna storage from a URL or a path.

* no ``--storage``: a journal file, ``<output_root>/studies/bench.journal``
  (``bench.io.output_root()``: ``$BENCH_HOME`` or ``./runs``; Optuna's
  ``JournalStorage`` + ``JournalFileBackend``; several processes on one machine
  share it through a lock file beside it);
* a path (or ``journal:PATH``): a journal file at that path;
* any SQLAlchemy URL (``postgresql://``, ``mysql://``, ``sqlite:///``):
  ``RDBStorage`` with heartbeats, so a trial whose worker died (SIGKILL, power
  loss) is marked FAIL once its heartbeat is older than the grace period, and
  ``RetryFailedTrialCallback`` enqueues it again with the same parameters.

Journal storage has no heartbeat in Optuna 5.1, so for it the suite records
each trial's host and process id (user attributes ``host``, ``pid``) and fails
(and re-enqueues) RUNNING trials whose process is gone on this host: see
:func:`fail_dead_local_trials`.
"""

from __future__ import annotations

import os
import socket
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from bench.errors import UserError
from bench.io import output_root

RDB_SCHEMES = ("postgresql", "postgres", "mysql", "sqlite", "mariadb", "oracle", "mssql")
DEFAULT_HEARTBEAT_S = 30
RETRY_ATTR = "retried_from"


def default_journal() -> Path:
    """The journal used without ``--storage``: under the output root, never in the source tree."""
    return output_root() / "studies" / "bench.journal"


def is_rdb(url: str) -> bool:
    return url.split(":", 1)[0].split("+", 1)[0].lower() in RDB_SCHEMES


def describe(url: str | None, name=str) -> str:
    """The URL without its password, for messages and logs; ``name`` shows a journal file's path
    (the tables: :func:`bench.paths.shown_path`, never an absolute path)."""
    if not url:
        return f"journal file {name(default_journal())}"
    if not is_rdb(url) and "://" not in url:
        return f"journal file {name(url[len('journal:'):] if url.startswith('journal:') else url)}"
    if is_rdb(url) and "@" in url:
        scheme, rest = url.split("://", 1)
        creds, host = rest.rsplit("@", 1)
        user = creds.split(":", 1)[0]
        return f"{scheme}://{user}:***@{host}" if ":" in creds else url
    return url


def normalise_url(url: str) -> str:
    """``postgresql://`` -> ``postgresql+psycopg://`` (psycopg 3; SQLAlchemy's default is psycopg2)."""
    scheme, sep, rest = url.partition("://")
    if scheme in ("postgresql", "postgres") and sep:
        return f"postgresql+psycopg://{rest}"
    return url


def open_storage(url: str | None, heartbeat_s: int = DEFAULT_HEARTBEAT_S):
    """An Optuna storage for ``url`` (see the module docstring); UserError when unreachable."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    if url and is_rdb(url):
        return _open_rdb(url, heartbeat_s)
    if url and "://" in url:
        raise UserError(f"storage URL '{describe(url)}' has an unsupported scheme; use a journal file path "
                        f"or one of {', '.join(s + '://' for s in RDB_SCHEMES[:3])}...")
    path = Path(url[len("journal:"):] if url and url.startswith("journal:") else (url or default_journal()))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return JournalStorage(JournalFileBackend(str(path)))
    except OSError as exc:
        raise UserError(f"cannot open the journal file '{path}' ({exc.strerror or exc}); "
                        f"choose a writable storage path", settings=["storage"]) from None
    except optuna.exceptions.OptunaError as exc:
        raise UserError(f"cannot open the journal file '{path}': {exc}") from None


# PostgreSQL advisory-lock key / MySQL named lock serialising Optuna's table creation
SCHEMA_LOCK_KEY = 0x62656E63  # "benc"
SCHEMA_LOCK_NAME = "bench_optuna_schema"
SCHEMA_TRIES = 6


def _open_rdb(url: str, heartbeat_s: int):
    """``RDBStorage`` for ``url``; safe when several workers start together on an empty database.

    Optuna's ``RDBStorage.__init__`` runs ``metadata.create_all`` and stamps its
    version tables without any lock, so two processes creating the schema of an
    empty PostgreSQL database at once collide in the catalogue
    (``UniqueViolation ... pg_type_typname_nsp_index``).  Optuna offers no lock of
    its own, so this is written by hand: on PostgreSQL (``pg_advisory_lock``) and
    MySQL/MariaDB (``GET_LOCK``) the construction is serialised by a server-side
    lock held on a separate connection (the first worker creates the tables, the
    others wait and then find them); on every backend an integrity or "already
    exists" error from the creation is retried with backoff.
    """
    import optuna
    from optuna.storages import RDBStorage
    from sqlalchemy import exc as sa_exc

    import inspect
    import random
    import warnings

    new_api = "heartbeat_stale_trial_callback" in inspect.signature(RDBStorage).parameters
    callback = {"heartbeat_stale_trial_callback" if new_api else "failed_trial_callback": _retry_callback()}
    last: Exception | None = None
    for attempt in range(SCHEMA_TRIES):
        try:
            with _schema_lock(url), warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                return RDBStorage(normalise_url(url), engine_kwargs={"pool_pre_ping": True, **_connect_timeout(url)},
                                  heartbeat_interval=heartbeat_s, grace_period=4 * heartbeat_s, **callback)
        except ModuleNotFoundError as exc:
            raise UserError(f"storage {describe(url)} needs the Python package '{exc.name}'; "
                            f"pip install it (PostgreSQL: psycopg[binary])") from None
        except (sa_exc.IntegrityError, sa_exc.ProgrammingError) as exc:
            # another process is creating the same tables right now: wait for it and look again
            if isinstance(exc, sa_exc.ProgrammingError) and "exist" not in str(exc).lower():
                raise UserError(f"storage {describe(url)} rejected Optuna's tables: {_first_line(exc)}; "
                                f"check that the user may create tables in that database") from None
            last = exc
            time.sleep(min(4.0, 0.2 * 2 ** attempt) * (1 + random.random()))
        except Exception as exc:  # sqlalchemy OperationalError, ArgumentError, ...
            raise UserError(f"cannot open storage {describe(url)}: {_first_line(exc)}; "
                            f"check that the server is running and the URL is right") from None
    raise UserError(f"storage {describe(url)}: creating Optuna's tables kept colliding with other workers "
                    f"creating them at the same time ({SCHEMA_TRIES} tries; last: {_first_line(last)}); "
                    f"rerun the command: the tables exist now")


def _first_line(exc: BaseException | None) -> str:
    text = str(exc).strip() if exc is not None else ""
    return (text.splitlines()[0] if text else type(exc).__name__)[:300]


@contextmanager
def _schema_lock(url: str) -> Iterator[None]:
    """Hold a server-side lock (PostgreSQL advisory lock, MySQL GET_LOCK) while the body runs.

    Other backends (SQLite, ...) get no lock; the caller's retry covers them."""
    scheme = url.split(":", 1)[0].split("+", 1)[0].lower()
    if scheme not in ("postgresql", "postgres", "mysql", "mariadb"):
        yield
        return
    import sqlalchemy

    engine = sqlalchemy.create_engine(normalise_url(url), poolclass=sqlalchemy.pool.NullPool,
                                      **_connect_timeout(url))
    try:
        with engine.connect() as conn:
            if scheme.startswith("postgres"):
                conn.execute(sqlalchemy.text("SELECT pg_advisory_lock(:k)"), {"k": SCHEMA_LOCK_KEY})
                unlock = sqlalchemy.text("SELECT pg_advisory_unlock(:k)"), {"k": SCHEMA_LOCK_KEY}
            else:
                conn.execute(sqlalchemy.text("SELECT GET_LOCK(:n, 120)"), {"n": SCHEMA_LOCK_NAME})
                unlock = sqlalchemy.text("SELECT RELEASE_LOCK(:n)"), {"n": SCHEMA_LOCK_NAME}
            conn.commit()
            try:
                yield
            finally:
                conn.execute(*unlock)
                conn.commit()
    finally:
        engine.dispose()


def _retry_callback():
    """Re-enqueue a stale trial with the same parameters (Optuna 5's name for RetryFailedTrialCallback)."""
    import warnings

    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        cls = getattr(optuna.storages, "RetryHeartbeatStaleTrialCallback", None) or \
            optuna.storages.RetryFailedTrialCallback
        return cls(max_retry=3, inherit_intermediate_values=False)


def _connect_timeout(url: str) -> dict[str, Any]:
    if url.startswith(("postgresql", "postgres")):
        return {"connect_args": {"connect_timeout": 10}}
    return {}


def has_heartbeat(storage) -> bool:
    from optuna.storages._heartbeat import is_heartbeat_enabled

    return is_heartbeat_enabled(storage)


# ------------------------------------------------- dead workers on journal storage
def worker_identity() -> dict[str, Any]:
    return {"host": socket.gethostname(), "pid": os.getpid()}


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    # a zombie (killed child not yet reaped) is dead too
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


def fail_dead_local_trials(study) -> list[int]:
    """RUNNING trials of this host whose process is gone: FAIL them and enqueue a retry.

    This is what RDBStorage's heartbeat + RetryFailedTrialCallback do, for
    storages without a heartbeat (journal files are local to one machine).
    Returns the numbers of the trials failed.
    """
    from optuna.trial import TrialState

    host = socket.gethostname()
    failed = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if t.user_attrs.get("host") != host or not t.user_attrs.get("pid"):
            continue
        if _pid_alive(int(t.user_attrs["pid"])):
            continue
        try:
            study._storage.set_trial_user_attr(t._trial_id, "fail_reason",
                                               f"worker process {t.user_attrs['pid']} on {host} died mid-trial")
            if not study._storage.set_trial_state_values(t._trial_id, state=TrialState.FAIL):
                continue
        except Exception:  # noqa: BLE001 - another worker failed it first
            continue
        failed.append(t.number)
        _enqueue_retry(study, t.params, t.number, t.system_attrs.get("failed_trial", t.number))
    return failed


def _enqueue_retry(study, params: dict, number: int, original: int, **attrs) -> None:
    """Queue ``params`` again as a new trial that records which trial it retries."""
    study.enqueue_trial(params, user_attrs={RETRY_ATTR: number, "retry_of_original": original, **attrs},
                        skip_if_exists=False)


SIGNAL_RETRIES = 1
"""How often a trial whose seed process was killed by a signal is re-queued with the same parameters."""


def requeue_once(trial, why: str) -> bool:
    """Enqueue ``trial``'s parameters again (the trial itself still FAILs), unless a trial of the
    same line was already re-queued for this reason ``SIGNAL_RETRIES`` times.  For a seed process
    killed from outside (a session's end, the out-of-memory killer): like a dead worker, the kill
    says nothing about the hyperparameters, so they get another try, not a silent hole in the
    study; a second kill of the same settings (memory they really need) is left FAILED.
    Returns whether a retry was queued."""
    done = int(trial.user_attrs.get("signal_retries", 0))
    if done >= SIGNAL_RETRIES:
        return False
    _enqueue_retry(trial.study, trial.params, trial.number, trial.user_attrs.get("retry_of_original", trial.number),
                   signal_retries=done + 1, retry_reason=why)
    return True
