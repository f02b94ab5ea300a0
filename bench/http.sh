#!/usr/bin/env bash
# Request latency of the API under load: wrk with 64 connections on GET poses and an image,
# against a real server on a temporary database. Usage: bench/http.sh [build dir]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
command -v wrk >/dev/null || { echo "needs wrk (apt-get install wrk)" >&2; exit 1; }
cmake --build "$build" --target posedb >/dev/null
source "$root/bench/server_lib.sh"
model="$(upload_ready "$root/tests/data/lbracket.stl")"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
for path in "/v1/models/$model/poses" "/v1/models/$model/poses/0/image.png?kind=shaded" "/healthz"; do
  echo "== GET $path"
  wrk -t2 -c64 -d10s --latency "$base$path" | grep -E "Latency|50%|90%|99%|Requests/sec|Non-2xx"
done
