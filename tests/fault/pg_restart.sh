#!/usr/bin/env bash
# PostgreSQL restarted under a running API node and worker (issue 17). The test starts a
# cluster of its own (scripts/pg-cluster: a restart would disturb the tests sharing
# POSEDB_TEST_POSTGRES_URL's) and makes posedb's sessions commit synchronously, so that a
# crash of the database loses nothing that was acknowledged. Uploads stream through the API
# node while the server is crashed and started again (pg_ctl -m immediate: recovery from the
# WAL) `rounds` times. Requests during an outage may be refused, as 503 problem+json only.
# At the end: both processes are up and never restarted, every acknowledged upload is there
# and ready with its poses, no job is left queued or running, and a model uploaded after the
# last restart is computed without anything being restarted (the pools and the LISTEN
# connection reconnected).
# Usage: POSEDB_BINARY=... tests/fault/pg_restart.sh [rounds]  (default 3). It needs the
#   PostgreSQL server binaries; without them it skips (exit 77), or fails when
#   POSEDB_REQUIRE_POSTGRES is set.
source "$(dirname "$0")/common.sh"
rounds="${1:-3}"
cluster="$("$root/scripts/pg-cluster" start 2>/dev/null)" || {
  echo "no PostgreSQL cluster could be started (Debian package postgresql-15)"
  [[ -n "${POSEDB_REQUIRE_POSTGRES:-}" ]] && exit 1
  exit 77
}
IFS=$'\t' read -r cluster_dir POSEDB_TEST_POSTGRES_URL <<<"$cluster"
source "$(dirname "$0")/pg_common.sh"
trap 'cleanup; "$root/scripts/pg-cluster" stop "$cluster_dir"' EXIT
url="$url%20-csynchronous_commit%3Don"
answers="$dir/answers"
: > "$answers"
: > "$dir/acked"
for name in api-a worker-1; do start "$name"; done
base="${bases[api-a]}"
part="$root/tests/data/lbracket.stl"

# upload_acked NAME QUERY: one upload; its model id into acked when it was acknowledged.
upload_acked() {
  local body
  body="$(call "$answers" --data-binary @"$part" "$base/v1/models?name=$1$2")"
  grep -qE '"model":\{"id":"m_' <<<"$body" &&
    sed -E 's/.*"model":\{"id":"([^"]+)".*/\1/' <<<"$body" >> "$dir/acked"
  return 0
}

for ((i = 1; i <= rounds; ++i)); do
  # Uploads in flight before, during and after the crash; distinct options, distinct models.
  ( for k in $(seq 0 15); do upload_acked "r$i-$k" "&min_tilt_deg=1.$i$k"; sleep 0.1; done ) &
  streaming=$!
  sleep 0.$((RANDOM % 5 + 3))
  "$root/scripts/pg-cluster" restart "$cluster_dir"
  wait "$streaming"
  sleep 1
done
restarted=$(grep -c "database system is ready to accept connections" "$cluster_dir/server.log")

# After the last restart, without restarting posedb: a new model is computed.
after="$(upload "after" "$part" "&min_tilt_deg=2.5")"
[[ -n "$after" ]] && echo "$after" >> "$dir/acked"
for _ in $(seq 240); do
  [[ "$(sql "SELECT COUNT(*) FROM jobs WHERE state IN ('queued', 'running')")" == 0 ]] && break
  sleep 0.5
done
acked=$(sort -u "$dir/acked" | wc -l)
ids="'$(sort -u "$dir/acked" | paste -sd, - | sed "s/,/','/g")'"
lost=$((acked - $(sql "SELECT COUNT(*) FROM models WHERE id IN ($ids)")))
not_ready=$(sql "SELECT COUNT(*) FROM models WHERE id IN ($ids) AND status <> 'ready'")
unfinished=$(sql "SELECT COUNT(*) FROM jobs WHERE state NOT IN ('succeeded', 'failed', 'canceled')")
failed=$(sql "SELECT COUNT(*) FROM jobs WHERE state <> 'succeeded'")
incomplete=$(sql "SELECT COUNT(*) FROM models m WHERE m.status = 'ready' AND (m.pose_count <> (SELECT COUNT(*) FROM poses p WHERE p.model_id = m.id) OR NOT EXISTS (SELECT 1 FROM renders r WHERE r.model_id = m.id AND r.pose_index >= 0))")
after_ready=$(sql "SELECT COUNT(*) FROM models WHERE id = '${after:-none}' AND status = 'ready'")
refused=$(awk '$1 == 503' "$answers" | wc -l)
bad=$(bad_answers "$answers")
alive=0
for name in "${!pids[@]}"; do kill -0 "${pids[$name]}" 2>/dev/null && alive=$((alive + 1)); done
exits=0
for name in "${!pids[@]}"; do kill -TERM "${pids[$name]}"; done
for name in "${!pids[@]}"; do wait "${pids[$name]}" && exits=$((exits + 1)); done
pids=()
echo "rounds=$rounds server_starts=$restarted requests=$(wc -l < "$answers")" \
     "refused_503=$refused bad_answers=$bad acknowledged_uploads=$acked lost=$lost" \
     "not_ready=$not_ready unfinished_jobs=$unfinished jobs_not_succeeded=$failed" \
     "incomplete_models=$incomplete after_restart_ready=$after_ready alive=$alive/2" \
     "clean_exits=$exits/2"
[[ $restarted -eq $((rounds + 1)) && $bad -eq 0 && $lost -eq 0 && $not_ready -eq 0 &&
   $unfinished -eq 0 && $incomplete -eq 0 && $after_ready -eq 1 && $acked -gt $rounds &&
   $alive -eq 2 && $exits -eq 2 ]]
