#!/usr/bin/env bash
# A frozen `posedb worker` past its lease on PostgreSQL (issue 17): a worker (2 s leases),
# started first and so the maintenance leader, claims a slow poses job and is frozen (SIGSTOP)
# while it runs, at a moment it holds no transaction open. An API node and a second worker
# share the database: the leadership must pass from the frozen leader once it lapses (10 s
# without a heartbeat), the new leader requeue the job, and the second worker complete it. The
# frozen one is then thawed (SIGCONT): it must learn that it lost the leadership, and its late
# write must be refused by the fence (it logs the job as lost) and change nothing. The job ends succeeded exactly once, with the poses and pictures
# its model counts; every process stays up; no request gets a 5xx.
# Usage: POSEDB_BINARY=... POSEDB_TEST_POSTGRES_URL=... tests/fault/pg_stale_worker.sh
source "$(dirname "$0")/common.sh"
source "$(dirname "$0")/pg_common.sh"
slow="$root/tests/data/meshes/odedstein-meshes/hammer.obj"
[[ -f "$slow" ]] || { echo "missing test mesh $slow"; exit 1; }
answers="$dir/answers"
: > "$answers"
start worker-1
for _ in $(seq 100); do
  grep -q "took the maintenance leadership" "$dir/worker-1.log" && break
  sleep 0.05
done
start api-a
base="${bases[api-a]}"

# Sessions of this schema idle inside a transaction that holds a lock here: a process frozen
# there would block the rescuer's writes.
open_transactions() {
  sql "SELECT COUNT(*) FROM pg_stat_activity a WHERE a.state LIKE 'idle in transaction%' AND
       EXISTS (SELECT 1 FROM pg_locks l JOIN pg_class c ON c.oid = l.relation JOIN
       pg_namespace n ON n.oid = c.relnamespace WHERE l.pid = a.pid AND n.nspname = '$schema')"
}

# Freeze the worker while it runs the slow job; a job that finished before the freeze landed
# does not count: try again with a fresh upload.
job="" holder=""
for try in 1 2 3; do
  body="$(call "$answers" --data-binary @"$slow" \
          "$base/v1/models?name=slow$try&format=obj&density=$((7800 + try))")"
  candidate="$(sed -E 's/.*"job":\{"id":"([^"]+)".*/\1/' <<<"$body")"
  [[ "$candidate" == j_* ]] || { echo "upload of the slow part failed: $body"; exit 1; }
  for _ in $(seq 400); do
    [[ "$(sql "SELECT state FROM jobs WHERE id = '$candidate'")" != queued ]] && break
    sleep 0.02
  done
  holder_pid="$(sql "SELECT lease_owner FROM jobs WHERE id = '$candidate'" | cut -d: -f2)"
  holder=""
  [[ "${pids[worker-1]}" == "$holder_pid" ]] && holder=worker-1
  [[ -n "$holder" ]] || continue
  kill -STOP "$holder_pid"
  for _ in $(seq 20); do
    [[ "$(open_transactions)" == 0 ]] && break
    kill -CONT "$holder_pid"
    sleep 0.01
    kill -STOP "$holder_pid"
  done
  if [[ "$(sql "SELECT state || '/' || attempts FROM jobs WHERE id = '$candidate'")" == running/1 ]]; then
    job="$candidate"
    break
  fi
  kill -CONT "$holder_pid"
done
[[ -n "$job" ]] || { echo "could not freeze a worker while it ran the slow job"; exit 1; }
frozen_led=$(grep -c "took the maintenance leadership" "$dir/$holder.log" || true)
frozen_at=$SECONDS
start worker-2

# The other worker rescues the job once the lease has run out, and completes it.
for _ in $(seq 600); do
  [[ "$(sql "SELECT state FROM jobs WHERE id = '$job'")" == succeeded ]] && break
  sleep 0.1
done
rerun_s=$((SECONDS - frozen_at))
state_while_frozen="$(sql "SELECT state FROM jobs WHERE id = '$job'")"
new_leader=$(grep -l "took the maintenance leadership" "$dir/api-a.log" "$dir/worker-2.log" |
             xargs -r -n1 basename | sed 's/\.log$//' | paste -sd, -)
rescuer=$(grep -l "job $job .*) succeeded" "$dir/worker-2.log" | wc -l)
kill -CONT "$holder_pid"

# The thawed worker finds its lease gone at its next write and drops its result.
for _ in $(seq 300); do
  grep -qE "job $job .*(lost|lease_lost)" "$dir/$holder.log" && break
  sleep 0.1
done
holder_lost=$(grep -cE "job $job .*(lost|lease_lost)" "$dir/$holder.log" || true)
for _ in $(seq 100); do
  grep -q "lost the maintenance leadership" "$dir/$holder.log" && break
  sleep 0.1
done
holder_stepped_down=$(grep -c "lost the maintenance leadership" "$dir/$holder.log" || true)
for _ in $(seq 120); do
  [[ "$(sql "SELECT COUNT(*) FROM jobs WHERE state IN ('queued', 'running')")" == 0 ]] && break
  sleep 0.5
done
sleep 1
state="$(sql "SELECT state FROM jobs WHERE id = '$job'")"
attempts="$(sql "SELECT attempts FROM jobs WHERE id = '$job'")"
model="$(sql "SELECT model_id FROM jobs WHERE id = '$job'")"
succeeded_logged=$(cat "$dir"/worker-*.log | grep -c "job $job .*) succeeded" || true)
holder_succeeded=$(grep -c "job $job .*) succeeded" "$dir/$holder.log" || true)
model_poses="$(sql "SELECT pose_count FROM models WHERE id = '$model'")"
stored_poses="$(sql "SELECT COUNT(*) FROM poses WHERE model_id = '$model'")"
stored_images="$(sql "SELECT COUNT(*) FROM renders WHERE model_id = '$model'")"
result_images="$(sql "SELECT result_json FROM jobs WHERE id = '$job'" |
                 grep -oE '"images":[0-9]+' | cut -d: -f2)"
missing_blobs="$(sql "SELECT COUNT(*) FROM renders r WHERE NOT EXISTS (SELECT 1 FROM blobs b
                      WHERE b.sha256 = r.sha256)")"
listed="$(call "$answers" "$base/v1/models/$model/poses" | grep -oE '"index":[0-9]+' | sort -u |
          wc -l)"
not_succeeded="$(sql "SELECT COUNT(*) FROM jobs WHERE state <> 'succeeded'")"
alive=0
for name in "${!pids[@]}"; do kill -0 "${pids[$name]}" 2>/dev/null && alive=$((alive + 1)); done
bad=$(awk '$1 >= 500' "$answers" | wc -l)
exits=0
for name in "${!pids[@]}"; do kill -TERM "${pids[$name]}"; done
for name in "${!pids[@]}"; do wait "${pids[$name]}" && exits=$((exits + 1)); done
pids=()
echo "frozen=$holder frozen_had_led=$frozen_led new_leader=${new_leader:-none}" \
     "rescued_by_worker_2=$rescuer frozen_stepped_down=$holder_stepped_down" \
     "rerun_after_s=$rerun_s state_while_frozen=$state_while_frozen final_state=$state" \
     "attempts=$attempts succeeded_logged=$succeeded_logged holder_succeeded=$holder_succeeded" \
     "holder_lease_lost=$holder_lost pose_count=$model_poses stored_poses=$stored_poses" \
     "listed_poses=$listed images=$stored_images/$result_images missing_blobs=$missing_blobs" \
     "jobs_not_succeeded=$not_succeeded alive=$alive/3 clean_exits=$exits/3 answers_5xx=$bad"
[[ $frozen_led -eq 1 && -n "$new_leader" && $rescuer -eq 1 && $holder_stepped_down -ge 1 &&
   "$state_while_frozen" == succeeded && "$state" == succeeded && "$attempts" -ge 2 &&
   $succeeded_logged -eq 1 && $holder_succeeded -eq 0 && $holder_lost -ge 1 &&
   "$model_poses" == "$stored_poses" && "$listed" == "$stored_poses" && "$model_poses" -gt 0 &&
   "$stored_images" == "$result_images" && $missing_blobs -eq 0 && $not_succeeded -eq 0 &&
   $alive -eq 3 && $exits -eq 3 && $bad -eq 0 ]]
