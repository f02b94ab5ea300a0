# Shared by the fault tests: start and stop `posedb serve`, wait for jobs. Source it.
set -euo pipefail

: "${POSEDB_BINARY:?set POSEDB_BINARY to the posedb executable}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"

# start_server DB [serve options...]: sets $pid and $base. The server's log goes to
# $SERVER_LOG when set (a database on a full disk has no room for it), else to DB.log.
start_server() {
  local db="$1"
  shift
  local out log
  log="${SERVER_LOG:-$db.log}"
  out="$(mktemp)"
  # The landing estimate stops at 1,000 drops or after 0.3 s: the fault tests upload large
  # scans (a 1,223-vertex hull drops slowly) and check jobs, not probabilities.
  "$POSEDB_BINARY" serve --db "$db" --port 0 --estimate-budget-s 0.3 --estimate-max-drops 1000 \
    "$@" > "$out" 2>> "$log" &
  pid=$!
  for _ in $(seq 200); do
    grep -q listening "$out" 2>/dev/null && break
    sleep 0.05
  done
  grep -q listening "$out" || { echo "server did not start"; cat "$log"; exit 1; }
  base="http://127.0.0.1:$(sed -E 's/.*:([0-9]+)$/\1/' "$out")"
  rm -f "$out"
}

# upload NAME FILE [query]: prints the model id when the server acknowledged the upload.
upload() {
  local name="$1" file="$2" query="${3:-}"
  local body
  body="$(curl -s --max-time 10 -w '\n%{http_code}' --data-binary @"$file" \
          "$base/v1/models?name=$name$query" 2>/dev/null)" || return 0
  local code="${body##*$'\n'}"
  if [[ "$code" == 202 || "$code" == 200 ]]; then
    sed -E 's/.*"model":\{"id":"([^"]+)".*/\1/' <<<"${body%$'\n'*}"
  fi
}

# wait_all_jobs_final SECONDS: until no job is queued or running.
wait_all_jobs_final() {
  local deadline=$((SECONDS + $1))
  while ((SECONDS < deadline)); do
    local jobs
    jobs="$(curl -s "$base/v1/jobs?limit=500")"
    if ! grep -qE '"state":"(queued|running)"' <<<"$jobs"; then return 0; fi
    sleep 0.5
  done
  return 1
}

# call ANSWERS [curl options...] URL: one request; prints the body and appends
# "<status> <content type> <problem type>" to the file ANSWERS (status 000: no response).
call() {
  local answers="$1"
  shift
  local body
  body="$(curl -s --max-time 20 -w '\n%{http_code} %{content_type}' "$@" 2>/dev/null)" || true
  local line="${body##*$'\n'}"
  body="${body%$'\n'*}"
  local code="${line%% *}" content_type="${line#* }" type
  [[ "$code" =~ ^[0-9]{3}$ ]] || code=000
  type="$(grep -oE '"type":"urn:posedb:problem:[a-z_]+"' <<<"$body" | head -1 |
          cut -d'"' -f4)" || true
  echo "$code ${content_type:--} ${type:--}" >> "$answers"
  printf '%s' "$body"
}

# bad_answers ANSWERS: the answers that are 5xx other than 503/507 as problem+json.
bad_answers() {
  awk '$1 >= 500 && !(($1 == 503 || $1 == 507) && $2 ~ /application\/problem\+json/)' "$1" |
    wc -l
}

integrity() { sqlite3 "$1" "PRAGMA integrity_check;"; }

# free_bytes DIR: the bytes an unprivileged writer may still write on DIR's file system.
free_bytes() { echo $(($(stat -f -c '%a * %S' "$1"))); }

# allocated_bytes FILE...: the bytes the files occupy on disk (missing files: 0).
allocated_bytes() {
  local total=0 f
  for f in "$@"; do
    [[ -e "$f" ]] && total=$((total + $(stat -c '%b * %B' "$f")))
  done
  echo "$total"
}
