#!/usr/bin/env bash
# Issue 15's match time as the server's own timing_ms.total, on the realistic perspective cell
# frames of match_scene_benchmark (1280 x 960, 500 mm up, tilted 2.5 and 10 degrees, barrel
# distortion, 1 to 8 parts of 9 models): the models uploaded as STL and analysed by the server's
# own poses jobs, each frame's camera created through the API with its lens, pose and empty
# table, the frames sent as PNG, JPEG and raw gray (bench/match_cell_server.py).
# Usage: bench/match_cell_server.sh [build dir] [frames per camera] [repeat] [queries]
#   queries: extra /v1/match parameters, for example outline=0 (a robot needs no outline);
#   several, space-separated, are measured one after the other on the same server and frames
#   ("outline=1 outline=0").
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
frames="${2:-12}"
repeat="${3:-5}"
query="${4:-}"
cmake --build "$build" --target posedb match_scene_benchmark >/dev/null
source "$root/bench/server_lib.sh"
scenes="$dir/scenes"
mkdir -p "$scenes"
"$build/bench/match_scene_benchmark" --frames "$frames" --touching 0 --save "$scenes" \
  > "$dir/in_process.txt" 2> "$dir/in_process.log"
ids=()
for stl in $(ls "$scenes"/model_*.stl | sort -V); do
  ids+=("$(curl -s --data-binary @"$stl" "$base/v1/models?name=$(basename "$stl" .stl)" |
           sed -E 's/.*"model":\{"id":"([^"]+)".*/\1/')")
done
for id in "${ids[@]}"; do
  for _ in $(seq 1200); do
    status="$(curl -s "$base/v1/models/$id" | grep -oE '"status":"[a-z]+"' | head -1)"
    [[ "$status" == '"status":"ready"' || "$status" == '"status":"failed"' ]] && break
    sleep 0.5
  done
  [[ "$status" == '"status":"ready"' ]] || { echo "model $id: $status" >&2; exit 1; }
done
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)," \
  "load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u '+%Y-%m-%d %H:%M UTC')"
# Each query in turn against the same server and frames (space-separated; "" for the defaults).
read -r -a queries <<< "$query"
[[ ${#queries[@]} -gt 0 ]] || queries=("")
for q in "${queries[@]}"; do
  python3 "$root/bench/match_cell_server.py" "$port" "$scenes" "$(IFS=,; echo "${ids[*]}")" \
    "$repeat" "$q"
done
echo "in-process (match_scene_benchmark on the same frames, MatchResult::timing.total_ms):"
grep -E "^### |Match time|^\| all|^Missed" "$dir/in_process.txt"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
