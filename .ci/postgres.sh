#!/usr/bin/env bash
# Start a throw-away PostgreSQL server on loopback for the shared-storage search test and
# print its URL. Installs Debian's postgresql package when the machine lacks it. Prints
# nothing (and the test skips, saying why) if the server cannot be had here.
set -u
if ! command -v pg_ctlcluster >/dev/null 2>&1; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql) \
        >/dev/null 2>&1 || exit 0
fi
ver=$(ls /usr/lib/postgresql 2>/dev/null | sort -n | tail -1)
[ -n "$ver" ] || exit 0
if ! pg_lsclusters -h 2>/dev/null | grep -q "^$ver main"; then
    pg_createcluster "$ver" main >/dev/null 2>&1 || exit 0
fi
pg_ctlcluster "$ver" main start >/dev/null 2>&1 || pg_lsclusters -h | grep -q online || exit 0
su postgres -c "psql -q -c \"DO \\\$\\\$BEGIN IF NOT EXISTS (SELECT FROM pg_roles WHERE rolname='mechacell') THEN CREATE ROLE mechacell LOGIN PASSWORD 'mechacell'; END IF; END\\\$\\\$;\"" >/dev/null 2>&1 || exit 0
su postgres -c "psql -q -tc \"SELECT 1 FROM pg_database WHERE datname='mechacell'\"" | grep -q 1 \
    || su postgres -c "createdb -O mechacell mechacell" >/dev/null 2>&1 || exit 0
echo "postgresql+psycopg2://mechacell:mechacell@127.0.0.1:5432/mechacell"
