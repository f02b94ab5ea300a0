#!/usr/bin/env bash
# Request latency of the API under load: wrk with 64 connections on GET poses and an image,
# against a real server on a temporary database. Usage: bench/http.sh [build dir]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
command -v wrk >/dev/null || { echo "needs wrk (apt-get install wrk)" >&2; exit 1; }
cmake --build "$build" --target posedb >/dev/null
dir="$(mktemp -d)"
trap 'kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; rm -rf "$dir"' EXIT
"$build/server/posedb" serve --db "$dir/db.sqlite" --port 0 > "$dir/out" 2> "$dir/log" &
pid=$!
for _ in $(seq 100); do grep -q listening "$dir/out" 2>/dev/null && break; sleep 0.1; done
port="$(sed -E 's/.*:([0-9]+)$/\1/' "$dir/out")"
base="http://127.0.0.1:$port"
model="$(curl -s --data-binary @"$root/tests/data/lbracket.stl" "$base/v1/models?name=bench" |
         sed -E 's/.*"model":\{"id":"([^"]+)".*/\1/')"
for _ in $(seq 200); do
  curl -s "$base/v1/models/$model" | grep -q '"status":"ready"' && break
  sleep 0.1
done
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
for path in "/v1/models/$model/poses" "/v1/models/$model/poses/0/image.png?kind=shaded" "/healthz"; do
  echo "== GET $path"
  wrk -t2 -c64 -d10s --latency "$base$path" | grep -E "Latency|50%|90%|99%|Requests/sec|Non-2xx"
done
