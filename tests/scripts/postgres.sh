#!/usr/bin/env bash
# A private PostgreSQL server for the tests: `tests/scripts/postgres.sh start DIR`
# creates a cluster in DIR (initdb; as the `postgres` user when run as root,
# since initdb refuses root), starts it on a free port listening on 127.0.0.1
# only, creates the database `brickplan` and prints its URL on stdout;
# `tests/scripts/postgres.sh stop DIR` stops it. Installs the PostgreSQL
# server (Debian's package) when its binaries are missing, as the gate does
# for Chromium.
set -euo pipefail

usage() { echo "usage: $0 start|stop DIR" >&2; exit 2; }
[ $# -eq 2 ] || usage
cmd=$1
# Absolute: the commands below run from another folder.
dir=$(realpath -m "$2")

find_bin() {
    for d in /usr/lib/postgresql/*/bin; do
        if [ -x "$d/pg_ctl" ] && [ -x "$d/initdb" ]; then
            echo "$d"
            return 0
        fi
    done
    if command -v pg_ctl >/dev/null 2>&1; then
        dirname "$(command -v pg_ctl)"
        return 0
    fi
    return 1
}

bin=$(find_bin || true)
if [ -z "$bin" ]; then
    echo "PostgreSQL's server binaries are missing: installing them (apt-get install postgresql)" >&2
    if [ "$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi
    $sudo apt-get update -qq >&2
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq postgresql >&2
    bin=$(find_bin) || { echo "no PostgreSQL server after installing it" >&2; exit 1; }
fi

# Commands run as the cluster's owner: `postgres` when we are root.
as_owner() {
    if [ "$(id -u)" -eq 0 ]; then
        # From a folder the owner may enter (the caller's may be private).
        cd /
        # runuser keeps no tty and needs no password; su is the fallback.
        if command -v runuser >/dev/null 2>&1; then
            runuser -u postgres -- "$@"
        else
            su postgres -s /bin/sh -c "$(printf '%q ' "$@")"
        fi
    else
        "$@"
    fi
}

case "$cmd" in
start)
    mkdir -p "$dir"
    if [ "$(id -u)" -eq 0 ]; then
        # The owner must reach the folder: a private temporary parent
        # (mktemp -d, mode 0700) is opened for traversal only.
        chown postgres "$dir"
        chmod go+x "$(dirname "$dir")"
    fi
    if [ ! -f "$dir/PG_VERSION" ]; then
        as_owner "$bin/initdb" -D "$dir" -U postgres --auth=trust -E UTF8 --no-locale >"$dir.initdb.log" 2>&1 \
            || { cat "$dir.initdb.log" >&2; exit 1; }
    fi
    # A free port: the kernel's pick for a socket bound to port 0.
    port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    as_owner "$bin/pg_ctl" -D "$dir" -l "$dir/server.log" -w -t 60 \
        -o "-c listen_addresses=127.0.0.1 -p $port -k $dir -c max_connections=200 -c fsync=off" start >&2 \
        || { cat "$dir/server.log" >&2; exit 1; }
    as_owner "$bin/psql" -h 127.0.0.1 -p "$port" -U postgres -d postgres -qAt \
        -c "CREATE DATABASE brickplan" >&2
    echo "postgres://postgres@127.0.0.1:$port/brickplan"
    ;;
stop)
    if [ -f "$dir/postmaster.pid" ]; then
        as_owner "$bin/pg_ctl" -D "$dir" -m immediate -w stop >&2 || true
    fi
    ;;
*) usage ;;
esac
