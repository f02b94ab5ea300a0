#!/usr/bin/env bash
# The database on a small tmpfs: upload parts (and let their poses jobs write renders) until
# the disk is full. Every answer must be a success, or 507 "disk_full" / 503 as
# problem+json, never another 5xx; the server must stay up; every model acknowledged before
# the disk filled must stay readable; PRAGMA integrity_check must pass; and once there is room
# again (deletes, then a bigger tmpfs), uploads must succeed and every job must end succeeded
# (a job attempt that found the disk full is retried). Deletes on the full disk must succeed
# and free space, and an upload after them must be acknowledged. KEEP=1 keeps the logs, not
# the tmpfs.
# Usage: POSEDB_BINARY=... tests/fault/disk_full.sh [size]   (tmpfs size, default 3m)
# Exit 77 (skipped) where tmpfs cannot be mounted.
source "$(dirname "$0")/common.sh"
size="${1:-3m}"
dir="$(mktemp -d)"
pid=""
cleanup() {
  [[ -z "$pid" ]] || kill -9 "$pid" 2>/dev/null || true
  umount "$dir/fs" 2>/dev/null || true
  [[ -n "${KEEP:-}" ]] || rm -rf "$dir"
}
trap cleanup EXIT
mkdir "$dir/fs"
if ! mount -t tmpfs -o "size=$size" tmpfs "$dir/fs" 2>/dev/null; then
  echo "skipped: cannot mount tmpfs"
  exit 77
fi
db="$dir/fs/posedb.sqlite"
answers="$dir/answers"
: > "$answers"
: > "$dir/acked"
export SERVER_LOG="$dir/server.log"
part="$root/tests/data/lbracket.stl"

# upload_part N: one upload with its own density, so each is a new model; prints the status.
# Its bytes are its own too (N spaces after the last line): identical content is stored once,
# and uploads of the same bytes would not fill the disk.
upload_part() {
  local body
  { cat "$part"; printf '%*s' "$1" ''; } > "$dir/upload.stl"
  body="$(call "$answers" --data-binary @"$dir/upload.stl" \
          "$base/v1/models?name=full$1&density=$((7000 + $1))")"
  local code
  code="$(tail -1 "$answers" | cut -d' ' -f1)"
  if [[ "$code" == 202 || "$code" == 200 ]]; then
    sed -E 's/.*"model":\{"id":"([^"]+)".*/\1/' <<<"$body" >> "$dir/acked"
  fi
  echo "$code"
}

start_server "$db" --workers 2 --lease-s 5
# Fill the disk: uploads a little apart, so jobs run and write renders in between.
n=0
full_answers=0
while ((n < 80 && full_answers < 4)); do
  n=$((n + 1))
  [[ "$(upload_part "$n")" == 507 ]] && full_answers=$((full_answers + 1))
  sleep 0.2
done
acked_before_full=$(wc -l < "$dir/acked")
# Jobs that were running when the disk filled end (or wait) now.
sleep 3

# While full: reads work, the server is alive, the file is sound.
readable=0
for id in $(cat "$dir/acked"); do
  call "$answers" "$base/v1/models/$id" | grep -q "\"id\":\"$id\"" && readable=$((readable + 1))
  call "$answers" "$base/v1/models/$id/poses" > /dev/null
done
call "$answers" "$base/v1/models?limit=100" > /dev/null
call "$answers" "$base/v1/jobs?limit=100" > /dev/null
healthz_while_full="$(call "$answers" "$base/healthz" | grep -c '"status":"ok"' || true)"
kill -0 "$pid" 2>/dev/null && alive_while_full=1 || alive_while_full=0
integrity_while_full="$(integrity "$db")"

# Free space by deleting two models: on the full disk, with the reserve beside the database
# released for them (issue 19). Both must succeed, give the file system back at least their
# uploads' bytes (the database and its WAL shrink; the volume's free space grows), and leave
# the file sound.
free_before_delete=$(free_bytes "$dir/fs")
db_before_delete=$(allocated_bytes "$db" "$db-wal")
reserve_before_delete=$(allocated_bytes "$db-reserve")
deleted=0
for id in $(head -2 "$dir/acked"); do
  call "$answers" -X DELETE "$base/v1/models/$id" > /dev/null
  if [[ "$(tail -1 "$answers" | cut -d' ' -f1)" == 204 ]]; then
    deleted=$((deleted + 1))
    sed -i "/^$id\$/d" "$dir/acked"
  fi
done
db_shrank_by=$((db_before_delete - $(allocated_bytes "$db" "$db-wal")))
disk_freed=$(($(free_bytes "$dir/fs") - free_before_delete))
integrity_after_delete="$(integrity "$db")"
two_uploads=$((2 * $(stat -c %s "$part")))
after_delete="$(upload_part 1000)"
# A little room: jobs claim again, and their results may not fit; then plenty of room.
mount -o remount,size=$(($(df -k --output=size "$dir/fs" | tail -1) + 384))k "$dir/fs"
sleep 3
mount -o remount,size=64m "$dir/fs"
after_grow=0
for k in 1 2 3; do
  [[ "$(upload_part $((2000 + k)))" == 202 ]] && after_grow=$((after_grow + 1))
done
wait_all_jobs_final 50 || { echo "jobs did not finish"; tail -20 "$SERVER_LOG"; exit 1; }
# With room again, the reserve the deletes used is back.
reserve_after_grow=$(allocated_bytes "$db-reserve")

# Afterwards: every acknowledged model that was not deleted is there and ready.
lost=0
not_ready=0
for id in $(cat "$dir/acked"); do
  model="$(call "$answers" "$base/v1/models/$id")"
  grep -q "\"id\":\"$id\"" <<<"$model" || { lost=$((lost + 1)); continue; }
  grep -q '"status":"ready"' <<<"$model" || not_ready=$((not_ready + 1))
done
jobs="$(curl -s "$base/v1/jobs?limit=500")"
failed_jobs=$(grep -o '"state":"failed"' <<<"$jobs" | wc -l || true)
full_507=$(awk '$1 == 507' "$answers" | wc -l)
wrong_507=$(awk '$1 == 507 && $3 != "urn:posedb:problem:disk_full"' "$answers" | wc -l)
bad=$(bad_answers "$answers")
# Nor any other failure: every answer is a 2xx, or 507/503 as problem+json.
unexpected=$(awk '$1 !~ /^2/ && !(($1 == 503 || $1 == 507) && $2 ~ /problem\+json/)' "$answers" |
               wc -l)
hit_full=$(grep -cE '\) (retry|failed): DISK_FULL \(disk_full\)' "$SERVER_LOG" || true)
kill -0 "$pid" 2>/dev/null && alive=1 || alive=0
kill -TERM "$pid"
exit_code=0
wait "$pid" || exit_code=$?
pid=""
final_integrity="$(integrity "$db")"
echo "tmpfs=$size uploads=$((n + 4)) acked_before_full=$acked_before_full answers_507=$full_507" \
     "bad_5xx=$bad unexpected_answers=$unexpected wrong_507_reason=$wrong_507" \
     "job_attempts_hit_full=$hit_full readable_while_full=$readable/$acked_before_full" \
     "healthz_while_full=$healthz_while_full alive_while_full=$alive_while_full" \
     "integrity_while_full=$integrity_while_full deleted_while_full=$deleted/2" \
     "reserve_before_delete=$reserve_before_delete db_shrank_by=$db_shrank_by" \
     "disk_freed=$disk_freed two_uploads=$two_uploads" \
     "integrity_after_delete=$integrity_after_delete reserve_after_grow=$reserve_after_grow" \
     "upload_after_delete=$after_delete uploads_after_grow=$after_grow/3 lost=$lost" \
     "not_ready=$not_ready failed_jobs=$failed_jobs alive=$alive exit=$exit_code" \
     "final_integrity=$final_integrity"
[[ -n "${KEEP:-}" ]] && echo "kept $dir"
[[ $full_507 -gt 0 && $bad -eq 0 && $unexpected -eq 0 && $wrong_507 -eq 0 &&
   $readable -eq $acked_before_full &&
   $healthz_while_full -eq 1 && $alive_while_full -eq 1 && $integrity_while_full == ok &&
   $deleted -eq 2 && $db_shrank_by -ge $two_uploads && $disk_freed -ge $two_uploads &&
   $integrity_after_delete == ok && $after_delete == 202 &&
   $reserve_after_grow -eq $reserve_before_delete && $reserve_before_delete -gt 0 &&
   $after_grow -eq 3 && $lost -eq 0 && $not_ready -eq 0 && $failed_jobs -eq 0 &&
   $alive -eq 1 && $exit_code -eq 0 && $final_integrity == ok ]]
