#!/usr/bin/env bash
# kill -9 rounds on PostgreSQL (issue 17): two API nodes (serve --workers 0) and two `posedb
# worker` processes (2 s leases) share one database. Each round sends two uploads and a drop
# test to live API nodes, then SIGKILLs one of the four processes at random and starts it
# again. At the end: every acknowledged upload is there and ready, every acknowledged drop
# test succeeded with exactly one drop run, no job is left queued or running, and every ready
# model has the poses and pictures it counts.
# Usage: POSEDB_BINARY=... POSEDB_TEST_POSTGRES_URL=... tests/fault/pg_kill_rounds.sh [rounds]
#   (default 10; 200 for the long run). Without POSEDB_TEST_POSTGRES_URL it skips (exit 77),
#   or fails when POSEDB_REQUIRE_POSTGRES is set.
source "$(dirname "$0")/common.sh"
rounds="${1:-10}"
source "$(dirname "$0")/pg_common.sh"

names=(api-a api-b worker-1 worker-2)
for name in "${names[@]}"; do start "$name"; done
part="$root/tests/data/lbracket.stl"
: > "$dir/acked"
: > "$dir/drops"
for ((i = 1; i <= rounds; ++i)); do
  api="api-$([[ $((RANDOM % 2)) == 0 ]] && echo a || echo b)"
  base="${bases[$api]}"
  # Uploads in flight when the kill comes: distinct options make each a new model.
  for k in 0 1; do
    ( id="$(upload "r$i-$k" "$part" "&min_tilt_deg=1.$i$k")"
      [[ -n "$id" ]] && echo "$id" >> "$dir/acked" ) &
  done
  # A drop test of a model that is ready already, when there is one.
  ready="$(sql "SELECT id FROM models WHERE status = 'ready' ORDER BY random() LIMIT 1")"
  if [[ -n "$ready" ]]; then
    ( body="$(curl -s --max-time 10 -X POST "$base/v1/models/$ready/drops" \
                -d '{"drops": 50, "seed": 1}' 2>/dev/null)" || true
      job="$(grep -oE '"id":"j_[0-9a-f]+"' <<<"$body" | head -1 | cut -d'"' -f4)" || true
      [[ -n "$job" ]] && echo "$job" >> "$dir/drops" ) &
  fi
  sleep "0.$(( RANDOM % 9 + 1 ))$(( RANDOM % 10 ))"
  victim="${names[$((RANDOM % 4))]}"
  kill -9 "${pids[$victim]}" 2>/dev/null || true
  wait "${pids[$victim]}" 2>/dev/null || true
  echo "$victim" >> "$dir/killed"
  for job in $(jobs -p); do
    [[ " ${pids[*]} " == *" $job "* ]] || { wait "$job" 2>/dev/null || true; }
  done
  start "$victim"
done

# Every job ends: the leases of killed workers run out and the survivors rescue them.
deadline=$((SECONDS + 600))
while ((SECONDS < deadline)) && [[ "$(sql "SELECT COUNT(*) FROM jobs WHERE state IN ('queued', 'running')")" != 0 ]]; do
  sleep 0.5
done
acked=$(sort -u "$dir/acked" | wc -l)
ids="'$(sort -u "$dir/acked" | paste -sd, - | sed "s/,/','/g")'"
drop_ids="'$(sort -u "$dir/drops" | paste -sd, - | sed "s/,/','/g")'"
lost=$((acked - $(sql "SELECT COUNT(*) FROM models WHERE id IN ($ids)")))
not_ready=$(sql "SELECT COUNT(*) FROM models WHERE id IN ($ids) AND status <> 'ready'")
unfinished=$(sql "SELECT COUNT(*) FROM jobs WHERE state NOT IN ('succeeded', 'failed', 'canceled')")
drops=$(sort -u "$dir/drops" | wc -l)
drops_not_once=$(sql "SELECT COUNT(*) FROM jobs j WHERE j.id IN ($drop_ids) AND (j.state <> 'succeeded' OR (SELECT COUNT(*) FROM drop_runs d WHERE d.job_id = j.id) <> 1)")
incomplete=$(sql "SELECT COUNT(*) FROM models m WHERE m.status = 'ready' AND (m.pose_count <> (SELECT COUNT(*) FROM poses p WHERE p.model_id = m.id) OR NOT EXISTS (SELECT 1 FROM renders r WHERE r.model_id = m.id AND r.pose_index >= 0))")
reruns=$(sql "SELECT COUNT(*) FROM jobs WHERE attempts > 1")
kills="$(sort "$dir/killed" | uniq -c | awk '{printf "%s%s=%s", (NR > 1 ? "," : ""), $2, $1}')"
for name in "${names[@]}"; do kill -TERM "${pids[$name]}"; done
for name in "${names[@]}"; do wait "${pids[$name]}" 2>/dev/null || true; done
pids=()
echo "rounds=$rounds kills=$kills acknowledged_uploads=$acked lost=$lost not_ready=$not_ready" \
     "drop_tests=$drops drop_tests_not_once=$drops_not_once unfinished_jobs=$unfinished" \
     "incomplete_models=$incomplete jobs_rerun=$reruns"
[[ $lost -eq 0 && $not_ready -eq 0 && $unfinished -eq 0 && $drops_not_once -eq 0 &&
   $incomplete -eq 0 && $acked -gt 0 ]]
