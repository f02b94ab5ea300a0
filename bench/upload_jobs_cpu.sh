#!/usr/bin/env bash
# CPU time of a SQLite server taking 8 uploads of the L bracket (distinct densities, so 8
# models) and running their poses jobs on one worker: the server's user + system seconds with
# its parse children, from its start to the last job's end, the wall time of the uploads and
# jobs, and the database and WAL sizes at the end (bench/RESULTS.md, issue 19's storage).
# Usage: bench/upload_jobs_cpu.sh POSEDB_BINARY
set -euo pipefail
export POSEDB_BINARY="$1"
source "$(dirname "$0")/../tests/fault/common.sh"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
start_server "$dir/db.sqlite" --workers 1
t0=$EPOCHREALTIME
for i in $(seq 8); do
  upload "m$i" "$root/tests/data/lbracket.stl" "&density=$((7000 + i))" > /dev/null
done
wait_all_jobs_final 300
t1=$EPOCHREALTIME
cpu=$(awk '{ print ($14 + $15 + $16 + $17) / 100 }' "/proc/$pid/stat")
wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
echo "cpu_s=$cpu wall_s=$wall db_bytes=$(stat -c %s "$dir/db.sqlite")" \
     "wal_bytes=$(stat -c %s "$dir/db.sqlite-wal")"
kill -TERM "$pid"
wait "$pid" || true
