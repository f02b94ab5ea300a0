# Shared by the PostgreSQL fault tests: a schema of their own on the cluster of
# POSEDB_TEST_POSTGRES_URL, and posedb processes on it by name. Source it after common.sh.
# Without POSEDB_TEST_POSTGRES_URL the test skips (exit 77), or fails when
# POSEDB_REQUIRE_POSTGRES is set.
if [[ -z "${POSEDB_TEST_POSTGRES_URL:-}" ]]; then
  echo "POSEDB_TEST_POSTGRES_URL is not set (scripts/test starts a cluster)"
  [[ -n "${POSEDB_REQUIRE_POSTGRES:-}" ]] && exit 1
  exit 77
fi
schema="fault_$$_$RANDOM"
psql "$POSEDB_TEST_POSTGRES_URL" -qc "CREATE SCHEMA $schema"
url="$POSEDB_TEST_POSTGRES_URL"
[[ "$url" == *\?* ]] && url="$url&" || url="$url?"
url="${url}options=-csearch_path%3D$schema"
dir="$(mktemp -d)"
declare -A pids bases
cleanup() {
  for name in "${!pids[@]}"; do
    kill -CONT "${pids[$name]}" 2>/dev/null || true
    kill -9 "${pids[$name]}" 2>/dev/null || true
  done
  wait 2>/dev/null || true
  psql "$POSEDB_TEST_POSTGRES_URL" -qc "SET client_min_messages = warning; DROP SCHEMA $schema CASCADE" || true
  [[ -n "${KEEP:-}" ]] && echo "kept $dir" || rm -rf "$dir"
}
trap cleanup EXIT
sql() { psql "$url" -Atc "$1"; }
# The landing estimate stops early: the tests check jobs, not probabilities (common.sh).
job_options=(--lease-s 2 --drop-threads 1 --estimate-budget-s 0.3 --estimate-max-drops 1000)

# start NAME: api-* (an API node, serve --workers 0; its base URL in bases[NAME]) or any other
# name (a `posedb worker` with one worker thread). Its pid in pids[NAME], its log NAME.log.
start() {
  local name="$1" out="$dir/$1.out"
  : > "$out"
  if [[ "$name" == api-* ]]; then
    "$POSEDB_BINARY" serve --db "$url" --port 0 --workers 0 "${job_options[@]}" \
      > "$out" 2>> "$dir/$name.log" &
  else
    "$POSEDB_BINARY" worker --db "$url" --workers 1 "${job_options[@]}" \
      > "$out" 2>> "$dir/$name.log" &
  fi
  pids[$name]=$!
  for _ in $(seq 400); do grep -qE "listening|worker running" "$out" && break; sleep 0.05; done
  grep -qE "listening|worker running" "$out" || { echo "$name did not start"; exit 1; }
  if [[ "$name" == api-* ]]; then
    bases[$name]="http://127.0.0.1:$(sed -E 's/.*:([0-9]+)$/\1/' "$out")"
  fi
}
