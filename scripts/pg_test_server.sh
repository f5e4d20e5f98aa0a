#!/usr/bin/env bash
# A throwaway PostgreSQL server on loopback for the tests (bench tune on RDB storage).
#
#   eval "$(scripts/pg_test_server.sh start)"   # installs if needed, starts, exports BENCH_TEST_PG_URL
#   scripts/pg_test_server.sh stop              # stops it and deletes its data folder
#
# Settings (environment): PGTEST_DIR (data folder, default /tmp/bench-pgtest),
# PGTEST_PORT (default 55432), PGTEST_DB (default bench_test).
# Installs Debian's `postgresql` package with apt-get when initdb is missing (root only).
# The cluster runs as the `postgres` user when started as root (PostgreSQL refuses root),
# listens on 127.0.0.1 only and trusts local connections: for tests, never for data.
# Everything but the final `export` line goes to stderr, so `eval "$(...)"` is safe.
set -euo pipefail

DIR="${PGTEST_DIR:-/tmp/bench-pgtest}"
PORT="${PGTEST_PORT:-55432}"
DB="${PGTEST_DB:-bench_test}"
log() { echo "pg_test_server: $*" >&2; }

find_bin() {
  local d
  for d in /usr/lib/postgresql/*/bin; do
    [ -x "$d/initdb" ] && { echo "$d"; return 0; }
  done
  command -v initdb >/dev/null 2>&1 && { dirname "$(command -v initdb)"; return 0; }
  return 1
}

as_pg() {  # run a command as the cluster owner
  if [ "$(id -u)" = 0 ]; then
    if command -v runuser >/dev/null 2>&1; then runuser -u postgres -- "$@"; else su postgres -s /bin/sh -c "$(printf '%q ' "$@")"; fi
  else
    "$@"
  fi
}

install_pg() {
  if [ "$(id -u)" != 0 ]; then
    log "initdb not found and not root: install PostgreSQL (apt-get install postgresql) first"; exit 1
  fi
  log "installing postgresql (apt-get)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >&2
  apt-get install -y -qq postgresql >&2
}

start() {
  local bin
  bin="$(find_bin)" || { install_pg; bin="$(find_bin)"; }
  if [ "$(id -u)" = 0 ] && ! id postgres >/dev/null 2>&1; then
    useradd --system --home-dir "$DIR" --shell /bin/sh postgres
  fi
  if [ -f "$DIR/data/postmaster.pid" ] && as_pg "$bin/pg_ctl" -D "$DIR/data" status >/dev/null 2>&1; then
    log "already running on port $PORT ($DIR)"
  else
    rm -rf "$DIR"
    mkdir -p "$DIR"
    [ "$(id -u)" = 0 ] && chown postgres "$DIR"
    as_pg "$bin/initdb" -D "$DIR/data" -U postgres -A trust -E UTF8 --no-sync >&2
    as_pg "$bin/pg_ctl" -D "$DIR/data" -l "$DIR/server.log" -w -t 60 \
      -o "-p $PORT -k $DIR -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=200" start >&2
  fi
  as_pg "$bin/psql" -h 127.0.0.1 -p "$PORT" -U postgres -tAc "SELECT 1 FROM pg_database WHERE datname='$DB'" \
    | grep -q 1 || as_pg "$bin/createdb" -h 127.0.0.1 -p "$PORT" -U postgres "$DB"
  log "PostgreSQL on 127.0.0.1:$PORT, database $DB (log $DIR/server.log)"
  echo "export BENCH_TEST_PG_URL=postgresql://postgres@127.0.0.1:$PORT/$DB"
}

stop() {
  local bin
  bin="$(find_bin)" || { log "no PostgreSQL installed"; return 0; }
  if [ -d "$DIR/data" ]; then
    as_pg "$bin/pg_ctl" -D "$DIR/data" -m fast -w stop >&2 || true
    rm -rf "$DIR"
  fi
  log "stopped"
}

case "${1:-start}" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
