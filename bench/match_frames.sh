#!/usr/bin/env bash
# POST /v1/match end to end, one request at a time, for the frames of
# bench/frame_decode_benchmark.cc (a 1280 x 960 and a 640 x 480 synthetic cell frame as PNG,
# JPEG and raw gray): the medians (and p90) of the server's own timing_ms read, decode and total
# over N requests per frame, against a real server on a temporary database (camera cell-1,
# 0.25 mm/px, the OpenBeam brace's index). Usage: bench/match_frames.sh [build dir] [N]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
n="${2:-40}"
cmake --build "$build" --target posedb frame_decode_benchmark >/dev/null
source "$root/bench/server_lib.sh"
upload_ready "$root/tests/data/lbracket.stl" >/dev/null
curl -s -o /dev/null -X POST "$base/v1/cameras" \
  -d '{"id":"cell-1","name":"frames","mm_per_px":0.25,"origin_px":[320,240]}'
"$build/bench/frame_decode_benchmark" --write-frames "$dir" >/dev/null
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)," \
  "load $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-26s %8s %13s %13s %13s\n' frame kB "read p50/p90" "decode p50/p90" "total p50/p90"
for file in "$dir"/*-*x*.*; do
  name="$(basename "$file")"
  query="camera=cell-1"
  if [[ "$name" == *.gray ]]; then
    size="${name#*-}"
    size="${size%.gray}"
    query="$query&width=${size%x*}&height=${size#*x}"
  fi
  # 'Expect:' off: a camera's HTTP client sends the body straight after the headers.
  for _ in $(seq "$n"); do
    curl -s -H 'Expect:' -H 'Content-Type: application/octet-stream' --data-binary @"$file" \
      "$base/v1/match?$query" | grep -oE '"timing_ms":\{[^}]*\}' | sed 's/"timing_ms"://'
  done | python3 -c '
import json, statistics, sys
rows = [json.loads(line) for line in sys.stdin]
def p(key, q):
    v = sorted(r[key] for r in rows)
    return v[min(len(v) - 1, int(q * len(v)))]
print(" ".join("%.2f/%.2f" % (p(k, 0.5), p(k, 0.9)) for k in ("read", "decode", "total")))
' | xargs printf '%-26s %8s %13s %13s %13s\n' "$name" "$(($(stat -c %s "$file") / 1000))"
done
