#!/usr/bin/env bash
# Load test of POST /v1/match: wrk with 64 connections posting one 640 x 480 PNG frame, first on
# an idle server, then while pose jobs run (the eight benchmark meshes, five times each), then
# while drop tests run, against a real server on a temporary database. Usage: bench/match_load.sh [build dir] [seconds]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
seconds="${2:-15}"
command -v wrk >/dev/null || { echo "needs wrk (apt-get install wrk)" >&2; exit 1; }
cmake --build "$build" --target posedb match_benchmark make_bench_meshes >/dev/null
source "$root/bench/server_lib.sh"
model="$(upload_ready "$root/tests/data/lbracket.stl")"
prepare_match
echo "== one match (server timing):"
curl -s --data-binary @"$dir/frame.png" -H 'Content-Type: image/png' \
  "$base/v1/match?camera=cell-1" | grep -oE '"(pose_index|x_mm|y_mm|theta_deg|score)":[^,]*|"timing_ms":\{[^}]*\}'
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
run() {
  wrk -t2 -c64 -d"${seconds}s" --latency -s "$dir/post.lua" "$base/v1/match?camera=cell-1" |
    grep -E "Latency|50%|90%|99%|Requests/sec|Non-2xx|requests in"
}
echo "== POST /v1/match, idle server"
run
echo "== POST /v1/match while pose jobs run"
mkdir -p "$dir/meshes"
"$build/bench/make_bench_meshes" "$dir/meshes" >/dev/null
# Each mesh five times with a different tolerance: distinct models, so 40 pose jobs queue up.
for tol in 2.1 2.2 2.3 2.4 2.5; do
  for mesh in "$dir"/meshes/*.stl; do
    curl -s -o /dev/null --data-binary @"$mesh" \
      "$base/v1/models?name=$(basename "$mesh" .stl)&normal_tol_deg=$tol"
  done
done
sleep 0.5
curl -s "$base/healthz"; echo
run
curl -s "$base/healthz"; echo
echo "== POST /v1/match while drop tests run (4 jobs of 200,000 drops on every core)"
for seed in 1 2 3 4; do
  curl -s -o /dev/null -X POST "$base/v1/models/$model/drops" -d "{\"drops\":200000,\"seed\":$seed}"
done
sleep 0.5
curl -s "$base/healthz"; echo
run
curl -s "$base/healthz"; echo
echo "== 503s answered (from the server's metrics):"
curl -s "$base/metrics" | grep -E 'route="/v1/match"' | grep -E 'status="(200|503)"' | head -4 || true
