#!/usr/bin/env bash
# SIGTERM under load: 8 clients issue GETs and uploads in a loop while pose jobs run, and the
# server is sent SIGTERM. It must exit 0 within its grace period plus 5 s, serve no request
# sent after the signal, and leave no job running in the file; no request that got an answer
# may get a 5xx other than 503 (a refused connection is fair while draining). Three times:
# with --grace-s 10 (running jobs finish), with --grace-s 0 (running jobs are interrupted and
# handed back to the queue), and with --grace-s 5 under a busy loop on every core. A last
# start on the same file must then show every acknowledged upload, end every job succeeded,
# and pass PRAGMA integrity_check.
# Usage: POSEDB_BINARY=... tests/fault/drain.sh [clients]   (default 8)
source "$(dirname "$0")/common.sh"
clients="${1:-8}"
dir="$(mktemp -d)"
pid=""
client_pids=()
hog_pids=()
trap 'touch "$dir/stop"; for p in "${client_pids[@]}" "${hog_pids[@]}"; do kill "$p" 2>/dev/null || true; done
      [[ -z "$pid" ]] || kill -9 "$pid" 2>/dev/null || true
      [[ -n "${KEEP:-}" ]] || rm -rf "$dir"' EXIT
db="$dir/posedb.sqlite"
meshes="$root/tests/data/meshes"
bracket="$root/tests/data/lbracket.stl"
# Past the grace period a job stops at its next progress point (every picture, analysis step
# and 20 ms of parsing), and index builds in flight finish: 0.3-0.5 s idle with --grace-s 0.
# Issue 19's bound: grace + 5 s, also under a CPU hog. (The workers' teardown once took 3 to
# 4 s of it: at nice 10 behind the hog; they now take the server's niceness back to stop.)
exit_slack_s=5

running_jobs() {
  sqlite3 -cmd '.timeout 5000' "$db" "SELECT COUNT(*) FROM jobs WHERE state = 'running'"
}

# client C PHASE: GETs and (at most 2) uploads against $base until $dir/stop appears. Each
# answer is a line "<start time> <status> <content type> <problem type>" in answers.C.PHASE.
client() {
  local c="$1" phase="$2"
  local answers="$dir/answers.$c.$phase" uploads=0 i=0 body code
  while [[ ! -e "$dir/stop" ]]; do
    i=$((i + 1))
    printf '%s ' "$EPOCHREALTIME" >> "$answers"
    case $((RANDOM % 5)) in
      0)
        if ((uploads < 2)); then
          uploads=$((uploads + 1))
          local density=$((10000 + 1000 * c + 100 * phase + i))
          body="$(call "$answers" --data-binary @"$bracket" \
                  "$base/v1/models?name=c$c-$phase-$i&density=$density")"
          code="$(tail -1 "$answers" | cut -d' ' -f2)"
          if [[ "$code" == 202 || "$code" == 200 ]]; then
            sed -E 's/.*"model":\{"id":"([^"]+)".*/\1/' <<<"$body" >> "$dir/acked"
          fi
        else
          call "$answers" "$base/v1/models?limit=5" > /dev/null
        fi
        ;;
      1) call "$answers" "$base/healthz" > /dev/null ;;
      2) call "$answers" "$base/v1/jobs?limit=20" > /dev/null ;;
      3) call "$answers" "$base/v1/models?limit=5" > /dev/null ;;
      4) call "$answers" "$base/metrics" > /dev/null ;;
    esac
    [[ "$(tail -1 "$answers" | cut -d' ' -f2)" == 000 ]] && sleep 0.05
  done
}

# hog_start / hog_stop: a busy loop on every core, at the server's priority.
hog_start() {
  local i
  for ((i = 0; i < $(nproc); ++i)); do
    (while :; do :; done) &
    hog_pids+=($!)
  done
}
hog_stop() {
  local p
  for p in "${hog_pids[@]}"; do kill "$p" 2>/dev/null || true; done
  hog_pids=()
}

# drain_under_load PHASE GRACE_S [hog]: one server life under load (and a CPU hog on every
# core), ended by SIGTERM. Adds the phase's figures to $summary and returns non-zero when a
# check failed.
drain_under_load() {
  local phase="$1" grace="$2" hog="${3:-}"
  SERVER_LOG="$dir/phase$phase.log" start_server "$db" --workers 2 --grace-s "$grace"
  [[ -z "$hog" ]] || hog_start
  rm -f "$dir/stop"
  client_pids=()
  for ((c = 1; c <= clients; ++c)); do
    client "$c" "$phase" &
    client_pids+=($!)
  done
  # Let jobs start and clients get going, then signal while jobs run.
  for _ in $(seq 100); do
    [[ "$(running_jobs)" -gt 0 ]] && break
    sleep 0.05
  done
  sleep 1.5
  local running
  running="$(running_jobs)"
  local signaled_at="$EPOCHREALTIME"
  kill -TERM "$pid"
  local waited=0
  while kill -0 "$pid" 2>/dev/null && ((waited < 10 * (grace + 30))); do
    sleep 0.1
    waited=$((waited + 1))
  done
  local exit_s
  exit_s="$(awk -v a="$signaled_at" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }')"
  kill -9 "$pid" 2>/dev/null || true
  hog_stop
  local exit_code=0
  wait "$pid" || exit_code=$?
  pid=""
  touch "$dir/stop"
  wait "${client_pids[@]}" || true
  client_pids=()

  local answers
  answers="$(cat "$dir"/answers.*."$phase")"
  local total bad refused unavailable served_late
  total="$(wc -l <<<"$answers")"
  bad="$(awk '$2 >= 500 && $2 != 503' <<<"$answers" | wc -l)"
  unavailable="$(awk '$2 == 503' <<<"$answers" | wc -l)"
  refused="$(awk '$2 == "000"' <<<"$answers" | wc -l)"
  # Requests sent a second after the signal must not be served.
  served_late="$(awk -v t="$signaled_at" '$1 > t + 1 && $2 != "000" && $2 != 503' <<<"$answers" |
                 wc -l)"
  local log="$dir/phase$phase.log"
  local after_signal
  after_signal="$(sed -n '/: draining$/,$p' "$log")"
  local claimed_late finished interrupted handed left_running
  claimed_late="$(grep -c 'running: attempt' <<<"$after_signal" || true)"
  finished="$(grep -c ') succeeded' <<<"$after_signal" || true)"
  interrupted="$(grep -c ') interrupted' <<<"$after_signal" || true)"
  handed="$(grep -oE 'handed [0-9]+' <<<"$after_signal" | awk '{ n += $2 } END { print n + 0 }')"
  left_running="$(running_jobs)"
  local integrity_now
  integrity_now="$(integrity "$db")"
  summary+=" p${phase}_grace_s=$grace p${phase}_requests=$total p${phase}_5xx_not_503=$bad"
  summary+=" p${phase}_503=$unavailable p${phase}_refused=$refused"
  summary+=" p${phase}_served_after_signal=$served_late p${phase}_running_at_sigterm=$running"
  summary+=" p${phase}_finished_in_grace=$finished p${phase}_interrupted=$interrupted"
  summary+=" p${phase}_handed_back=$handed p${phase}_claimed_after_sigterm=$claimed_late"
  summary+=" p${phase}_left_running=$left_running p${phase}_exit=$exit_code"
  summary+=" p${phase}_exit_s=$exit_s p${phase}_integrity=$integrity_now"
  # Not checked: claimed_after_sigterm. server/cli_serve.cc drains the pool only once the
  # listener has stopped, so a worker that frees up in between may still claim a job (it is
  # then finished in the grace period or handed back, and left_running checks that).
  [[ $bad -eq 0 && $served_late -eq 0 && $left_running -eq 0 &&
     $exit_code -eq 0 && $handed -eq $interrupted && "$integrity_now" == ok ]] &&
    awk -v s="$exit_s" -v g="$grace" -v slack="$exit_slack_s" 'BEGIN { exit !(s <= g + slack) }'
}

# Several pose jobs queued before the first start.
: > "$dir/acked"
start_server "$db" --workers 0
for f in odedstein-meshes/hammer.obj ycb-scanned/YcbPowerDrill.obj \
         3mf-consortium-samples/core_heartgears.3mf debian-prusaslicer-shapes/M3x10_screw.stl \
         prusa-i3-mk3s/x-end-idler.stl diy8bit-openbeam/CardGuide.stl; do
  [[ -f "$meshes/$f" ]] || { echo "missing test mesh $meshes/$f"; exit 1; }
  id="$(upload "slow" "$meshes/$f" "&format=${f##*.}")"
  [[ -n "$id" ]] && echo "$id" >> "$dir/acked"
done
kill -TERM "$pid"
wait "$pid"
pid=""
queued_first=$(wc -l < "$dir/acked")

ok=1
summary="clients=$clients"
drain_under_load 1 10 || ok=0
drain_under_load 2 0 || ok=0
# Issue 19: the bound holds with every core busy (the jobs' uploads queue behind the hog too).
drain_under_load 3 5 hog || ok=0

# The last start finishes everything.
SERVER_LOG="$dir/final.log" start_server "$db" --workers 2
# Under load (and after the hog phase's uploads) some 40 jobs take their time.
wait_all_jobs_final 150 || { echo "jobs did not finish"; ok=0; }
acked=$(sort -u "$dir/acked" | wc -l)
lost=0
not_ready=0
while read -r id; do
  model="$(curl -s "$base/v1/models/$id")"
  grep -q "\"id\":\"$id\"" <<<"$model" || { lost=$((lost + 1)); continue; }
  grep -q '"status":"ready"' <<<"$model" || not_ready=$((not_ready + 1))
done < <(sort -u "$dir/acked")
not_succeeded="$(sqlite3 "$db" "SELECT COUNT(*) FROM jobs WHERE state <> 'succeeded'")"
jobs="$(sqlite3 "$db" "SELECT COUNT(*) FROM jobs")"
kill -TERM "$pid"
final_exit=0
wait "$pid" || final_exit=$?
pid=""
echo "$summary queued_before=$queued_first acknowledged_uploads=$acked lost=$lost" \
     "not_ready=$not_ready jobs_not_succeeded=$not_succeeded/$jobs final_exit=$final_exit" \
     "final_integrity=$(integrity "$db")"
[[ -n "${KEEP:-}" ]] && echo "kept $dir"
[[ $ok -eq 1 && $lost -eq 0 && $not_ready -eq 0 && $not_succeeded -eq 0 && $final_exit -eq 0 &&
   "$(integrity "$db")" == ok ]]
