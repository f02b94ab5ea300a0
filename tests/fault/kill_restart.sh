#!/usr/bin/env bash
# SIGKILL the server at random moments during uploads and jobs, many times; restart each time.
# Every acknowledged upload must be there at the end, every job must end (succeeded), and the
# database must pass PRAGMA integrity_check after every kill.
# Usage: POSEDB_BINARY=... tests/fault/kill_restart.sh [kills]   (default 20; 200 for the long run)
source "$(dirname "$0")/common.sh"
kills="${1:-20}"
dir="$(mktemp -d)"
trap 'kill -9 "$pid" 2>/dev/null || true; [[ -n "${KEEP:-}" ]] || rm -rf "$dir"' EXIT
db="$dir/posedb.sqlite"
parts=("$root/tests/data/lbracket.stl")
for extra in openbuilds-generated/corner_bracket.stl prusa-i3-mk3s/endstop-block.stl; do
  parts+=("$root/tests/data/meshes/$extra")
done
: > "$dir/acked"
integrity_ok=0
for ((i = 1; i <= kills; ++i)); do
  start_server "$db" --workers 2 --lease-s 2
  # Uploads in flight when the kill comes: distinct options make each a new model.
  for k in 0 1 2; do
    ( id="$(upload "k$i-$k" "${parts[$(( (i + k) % ${#parts[@]} ))]}" "&min_tilt_deg=1.$i$k")"
      [[ -n "$id" ]] && echo "$id" >> "$dir/acked" ) &
  done
  sleep "0.$(( RANDOM % 9 + 1 ))$(( RANDOM % 10 ))"
  kill -9 "$pid"
  wait "$pid" 2>/dev/null || true
  wait
  [[ "$(integrity "$db")" == ok ]] && integrity_ok=$((integrity_ok + 1))
done
start_server "$db" --workers 2 --lease-s 2
wait_all_jobs_final 300 || { echo "jobs did not finish"; exit 1; }
acked=$(sort -u "$dir/acked" | wc -l)
lost=0
not_done=0
while read -r id; do
  model="$(curl -s "$base/v1/models/$id")"
  grep -q "\"id\":\"$id\"" <<<"$model" || { lost=$((lost + 1)); continue; }
  grep -q '"status":"ready"' <<<"$model" || not_done=$((not_done + 1))
done < <(sort -u "$dir/acked")
failed_jobs=$(curl -s "$base/v1/jobs?limit=500" | grep -o '"state":"failed"' | wc -l || true)
[[ -n "${KEEP:-}" ]] && curl -s "$base/v1/jobs?limit=500" > "$dir/jobs.json" && echo "kept $dir"
kill -TERM "$pid"
wait "$pid" || true
echo "kills=$kills acknowledged_uploads=$acked lost=$lost not_ready=$not_done" \
     "failed_jobs=$failed_jobs integrity_ok=$integrity_ok/$kills final_integrity=$(integrity "$db")"
[[ $lost -eq 0 && $not_done -eq 0 && $failed_jobs -eq 0 && $integrity_ok -eq $kills ]]
