#!/usr/bin/env bash
# Overload of POST /v1/match (issue 8): measure the capacity with wrk (64 connections, closed
# loop), then offer twice that as an open-loop load (bench/open_loop.py: a fixed rate of new
# connections, one request each, so arrivals do not slow down when the server does), then
# probe single requests after the load stops until latency is back. Reports the share and
# latency of 200s and 503s, and the recovery time. A real server on a temporary database.
# (h2load -r was tried first: it keeps each finished connection open, so the server's threads
# wait out the keep-alive timeout and it measures that, not overload.)
# Usage: bench/match_overload.sh [build dir] [seconds of overload]   (needs wrk, python3)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
seconds="${2:-15}"
command -v wrk >/dev/null || { echo "needs wrk (apt-get install wrk)" >&2; exit 1; }
cmake --build "$build" --target posedb match_benchmark >/dev/null
source "$root/bench/server_lib.sh"
model="$(upload_ready "$root/tests/data/lbracket.stl")"
prepare_match
url="$base/v1/match?camera=cell-1"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"

# One request's latency in ms (curl's total time).
probe_ms() {
  curl -s -o /dev/null -w '%{http_code} %{time_total}\n' --data-binary @"$dir/frame.png" "$url" |
    awk '{printf "%s %.1f\n", $1, $2 * 1000}'
}
idle=()
for _ in $(seq 20); do idle+=("$(probe_ms | cut -d' ' -f2)"); done
idle_median="$(printf '%s\n' "${idle[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')"
echo "== idle: single request median ${idle_median} ms"

# Capacity: the 200s a second (wrk counts refusals as requests too).
wrk -t2 -c64 -d10s -s "$dir/post.lua" "$url" > "$dir/wrk.out"
capacity="$(awk '/requests in/ {total = $1; secs = $4 + 0} /Non-2xx/ {refused = $5}
                 END {printf "%d", (total - refused) / secs}' "$dir/wrk.out")"
echo "== capacity (wrk, 64 connections, 10 s): ${capacity} matches/s ($(grep -E 'requests in|Non-2xx' "$dir/wrk.out" | xargs))"
rate=$((2 * capacity))
echo "== overload: ${rate} requests/s offered, each on a new connection, ${seconds} s (bench/open_loop.py)"
python3 "$root/bench/open_loop.py" "$port" "/v1/match?camera=cell-1" "$dir/frame.png" "$rate" "$seconds"
echo "== recovery: single requests every 100 ms after the load stopped"
start=$(date +%s.%N)
for i in $(seq 50); do
  read -r code ms < <(probe_ms)
  now=$(date +%s.%N)
  if [[ "$code" == 200 ]] && awk -v m="$ms" -v i="$idle_median" 'BEGIN { exit !(m <= 2 * i + 2) }'; then
    printf "   back to %s ms (status %s) %.2f s after the load stopped\n" "$ms" "$code" "$(echo "$now - $start" | bc)"
    break
  fi
  sleep 0.1
done
curl -s -D - -o /dev/null "$base/healthz" | head -1 | sed 's/^/   healthz: /'
echo "== the server's own count (metrics):"
curl -s "$base/metrics" | grep -E '^posedb_http_requests_total' | grep -E 'status="(200|503)"' | head -8 || true
echo "== CPU seconds: server $(awk '{printf "%.1f", ($14 + $15) / 100}' /proc/$pid/stat)"
