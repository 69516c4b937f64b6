#!/usr/bin/env bash
# A throwaway PostgreSQL cluster for the tests that need one, never a system service:
#   scripts/postgres.sh start DIR   makes a cluster in DIR (initdb), starts it on a free loopback
#                                   port (pg_ctl) and prints the URL of its `postgres` database
#   scripts/postgres.sh stop DIR    stops it and removes DIR
#   scripts/postgres.sh pause DIR   stops the server and keeps its data; resume starts it again
#                                   on the same port (a database restarted under a running server)
# As root, the server runs as the `postgres` user (PostgreSQL refuses to run as root).
set -euo pipefail
what=${1:?start or stop}
dir=${2:?a folder}
bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)
if [ -z "$bin" ]; then
  echo "postgres.sh: PostgreSQL is not installed (scripts/setup.sh test installs Debian's postgresql)" >&2
  exit 1
fi
as=()
if [ "$(id -u)" -eq 0 ]; then as=(runuser -u postgres --); fi

case "$what" in
  start)
    mkdir -p "$dir"
    [ ${#as[@]} -eq 0 ] || chown postgres "$dir"
    "${as[@]}" "$bin/initdb" -D "$dir/data" -U postgres --auth=trust -E UTF8 >"$dir/initdb.log"
    # The first port from 55432 on that nothing answers on.
    port=55432
    while (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; do port=$((port + 1)); done
    echo "$port" >"$dir/port"
    "$0" resume "$dir"
    echo "postgres://postgres@127.0.0.1:$port/postgres"
    ;;
  resume)
    "${as[@]}" "$bin/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 60 \
      -o "-c listen_addresses=127.0.0.1 -p $(cat "$dir/port") -c unix_socket_directories=$dir -c max_connections=200" start >/dev/null
    ;;
  pause)
    "${as[@]}" "$bin/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null
    ;;
  stop)
    if [ -d "$dir/data" ]; then "${as[@]}" "$bin/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null || true; fi
    rm -rf "$dir"
    ;;
  *)
    echo "postgres.sh: start, stop, pause or resume, not $what" >&2
    exit 2
    ;;
esac
