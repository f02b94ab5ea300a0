#!/usr/bin/env bash
# Two servers on one database file with 2 s leases. The server that picks up a slow poses job
# is frozen (SIGSTOP) while it runs; the other must requeue the job when the lease runs out
# and complete it. The frozen one is then thawed (SIGCONT): its late completion must be
# refused (it logs the job as lost) and change nothing. The job ends succeeded exactly once,
# with as many poses stored as its model counts; both servers stay up; no request gets a
# 5xx; PRAGMA integrity_check passes.
# Usage: POSEDB_BINARY=... tests/fault/stale_worker.sh
source "$(dirname "$0")/common.sh"
dir="$(mktemp -d)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do
    kill -CONT "$p" 2>/dev/null || true
    kill -9 "$p" 2>/dev/null || true
  done
  [[ -n "${KEEP:-}" ]] || rm -rf "$dir"
}
trap cleanup EXIT
db="$dir/posedb.sqlite"
answers="$dir/answers"
: > "$answers"
slow="$root/tests/data/meshes/odedstein-meshes/hammer.obj"
[[ -f "$slow" ]] || { echo "missing test mesh $slow"; exit 1; }

SERVER_LOG="$dir/a.log" start_server "$db" --workers 1 --lease-s 2
pid_a=$pid base_a=$base
pids+=("$pid")
SERVER_LOG="$dir/b.log" start_server "$db" --workers 1 --lease-s 2
pid_b=$pid base_b=$base
pids+=("$pid")

# job_field JOB COLUMN: one column of the job's row, read straight from the file.
job_field() { sqlite3 -cmd '.timeout 5000' "$db" "SELECT $2 FROM jobs WHERE id = '$1'"; }

# Upload the slow part, plus small ones through both servers so both processes write to the
# file at the same time; freeze whichever server claims the slow job while it runs. A job
# that finished before the freeze landed does not count: try again with a fresh upload.
job=""
for try in 1 2 3; do
  body="$(call "$answers" --data-binary @"$slow" \
          "$base_a/v1/models?name=slow$try&format=${slow##*.}&density=$((7800 + try))")"
  candidate="$(sed -E 's/.*"job":\{"id":"([^"]+)".*/\1/' <<<"$body")"
  [[ "$candidate" == j_* ]] || { echo "upload of the slow part failed: $body"; exit 1; }
  uploads=()
  for k in 1 2 3; do
    call "$answers" --data-binary @"$root/tests/data/lbracket.stl" \
         "$base_a/v1/models?name=a$try$k&density=$((7000 + 10 * try + k))" > /dev/null &
    uploads+=($!)
    call "$answers" --data-binary @"$root/tests/data/lbracket.stl" \
         "$base_b/v1/models?name=b$try$k&density=$((7100 + 10 * try + k))" > /dev/null &
    uploads+=($!)
  done
  wait "${uploads[@]}"
  for _ in $(seq 400); do
    [[ "$(job_field "$candidate" state)" != queued ]] && break
    sleep 0.02
  done
  owner="$(job_field "$candidate" lease_owner)"
  holder_pid="$(cut -d: -f2 <<<"$owner")"
  if [[ "$holder_pid" == "$pid_a" || "$holder_pid" == "$pid_b" ]]; then
    kill -STOP "$holder_pid"
    # Frozen inside a write transaction, it would block the other server too: thaw, refreeze.
    for _ in 1 2 3 4 5; do
      sqlite3 -cmd '.timeout 500' "$db" 'BEGIN IMMEDIATE; ROLLBACK;' 2>/dev/null && break
      kill -CONT "$holder_pid"
      sleep 0.01
      kill -STOP "$holder_pid"
    done
    if [[ "$(job_field "$candidate" "state || '/' || attempts")" == running/1 ]]; then
      job="$candidate"
      break
    fi
    kill -CONT "$holder_pid"
  fi
done
[[ -n "$job" ]] || { echo "could not freeze a server while it ran the slow job"; exit 1; }
if [[ "$holder_pid" == "$pid_a" ]]; then
  holder=a other_base="$base_b"
else
  holder=b other_base="$base_a"
fi
frozen_at=$SECONDS

# The other server requeues the job once the lease has run out, and completes it.
for _ in $(seq 300); do
  [[ "$(job_field "$job" state)" == succeeded ]] && break
  sleep 0.1
done
rerun_s=$((SECONDS - frozen_at))
state_while_frozen="$(job_field "$job" state)"
kill -CONT "$holder_pid"

# The thawed server finds its lease gone at its next write and drops its result.
holder_log="$dir/$holder.log"
for _ in $(seq 300); do
  grep -qE "job $job .*(lost|lease_lost)" "$holder_log" && break
  sleep 0.1
done
holder_lost=$(grep -cE "job $job .*(lost|lease_lost)" "$holder_log" || true)
base="$other_base" wait_all_jobs_final 40 || { echo "jobs did not finish"; exit 1; }
sleep 1

# The job's one result, from either server.
state="$(job_field "$job" state)"
attempts="$(job_field "$job" attempts)"
model="$(job_field "$job" model_id)"
succeeded_logged=$(cat "$dir/a.log" "$dir/b.log" | grep -c "job $job .*) succeeded" || true)
holder_succeeded=$(grep -c "job $job .*) succeeded" "$holder_log" || true)
consistent=0
for b in "$base_a" "$base_b"; do
  pose_count="$(call "$answers" "$b/v1/models/$model" | grep -oE '"pose_count":[0-9]+' |
                cut -d: -f2)"
  listed="$(call "$answers" "$b/v1/models/$model/poses" | grep -oE '"index":[0-9]+' | sort -u |
            wc -l)"
  [[ -n "$pose_count" && "$pose_count" -gt 0 && "$pose_count" == "$listed" ]] &&
    consistent=$((consistent + 1))
done
stored_poses="$(sqlite3 "$db" "SELECT COUNT(*) FROM poses WHERE model_id = '$model'")"
model_poses="$(sqlite3 "$db" "SELECT pose_count FROM models WHERE id = '$model'")"
stored_images="$(sqlite3 "$db" "SELECT COUNT(*) FROM renders WHERE model_id = '$model'")"
result_images="$(job_field "$job" result_json | grep -oE '"images":[0-9]+' | cut -d: -f2)"
failed_jobs="$(sqlite3 "$db" "SELECT COUNT(*) FROM jobs WHERE state <> 'succeeded'")"
all_jobs="$(sqlite3 "$db" "SELECT COUNT(*) FROM jobs")"
alive=0
for p in "$pid_a" "$pid_b"; do kill -0 "$p" 2>/dev/null && alive=$((alive + 1)); done
healthy=0
for b in "$base_a" "$base_b"; do
  call "$answers" "$b/healthz" | grep -q '"status":"ok"' && healthy=$((healthy + 1))
done
bad=$(awk '$1 >= 500' "$answers" | wc -l)
busy=$(cat "$dir/a.log" "$dir/b.log" | grep -c "busy" || true)
exits=0
for p in "$pid_a" "$pid_b"; do kill -TERM "$p"; done
for p in "$pid_a" "$pid_b"; do wait "$p" && exits=$((exits + 1)); done
pids=()
integrity_now="$(integrity "$db")"
echo "frozen=$holder rerun_after_s=$rerun_s state_while_frozen=$state_while_frozen" \
     "final_state=$state attempts=$attempts succeeded_logged=$succeeded_logged" \
     "holder_succeeded=$holder_succeeded holder_lease_lost=$holder_lost" \
     "pose_count=$model_poses stored_poses=$stored_poses images=$stored_images/$result_images" \
     "api_consistent=$consistent/2 jobs_not_succeeded=$failed_jobs/$all_jobs alive=$alive/2" \
     "healthy=$healthy/2 clean_exits=$exits/2 answers_5xx=$bad busy_log_lines=$busy" \
     "integrity=$integrity_now"
[[ -n "${KEEP:-}" ]] && echo "kept $dir"
[[ "$state_while_frozen" == succeeded && "$state" == succeeded && "$attempts" -ge 2 &&
   $succeeded_logged -eq 1 && $holder_succeeded -eq 0 && $holder_lost -ge 1 &&
   "$model_poses" == "$stored_poses" && "$stored_images" == "$result_images" &&
   $consistent -eq 2 && $failed_jobs -eq 0 && $alive -eq 2 && $healthy -eq 2 && $exits -eq 2 &&
   $bad -eq 0 && "$integrity_now" == ok ]]
