"""Fixtures for the bench tune tests."""

from __future__ import annotations

import os

import pytest


@pytest.fixture
def pg_url() -> str:
    """BENCH_TEST_PG_URL (start one with `eval "$(scripts/pg_test_server.sh start)"`).

    Missing or unreachable: FAIL under CI=true, SKIP otherwise.
    """
    url = os.environ.get("BENCH_TEST_PG_URL")
    why = None
    if not url:
        why = "BENCH_TEST_PG_URL is not set (start a server: eval \"$(scripts/pg_test_server.sh start)\")"
    else:
        try:
            import sqlalchemy

            from bench.tune.storage import normalise_url

            engine = sqlalchemy.create_engine(normalise_url(url), connect_args={"connect_timeout": 5})
            with engine.connect() as conn:
                conn.execute(sqlalchemy.text("SELECT 1"))
            engine.dispose()
        except Exception as exc:  # noqa: BLE001
            why = f"PostgreSQL at BENCH_TEST_PG_URL is not reachable ({str(exc).splitlines()[0][:200]})"
    if why:
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(f"CI=true but {why}")
        pytest.skip(why)
    return url
