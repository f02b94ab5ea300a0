#!/usr/bin/env bash
# Times `posedb poses` from file to JSON on the benchmark meshes (hyperfine, whole process)
# and the geometry pipeline in-process (Google Benchmark), each mesh in binary STL and in the
# text formats users have (make_bench_meshes). Usage: bench/poses.sh [build dir]; with
# POSEDB_OLD=/path/to/old/posedb the old binary runs beside the new one in the same session.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
meshes="$build/bench-meshes"
command -v hyperfine >/dev/null || { echo "needs hyperfine (apt-get install hyperfine)" >&2; exit 1; }
cmake --build "$build" --target posedb make_bench_meshes poses_benchmark >/dev/null
mkdir -p "$meshes"
"$build/bench/make_bench_meshes" "$meshes"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
args=()
for mesh in "$meshes"/*.stl "$meshes"/*.obj "$meshes"/*.ply; do
  [[ -n "${POSEDB_OLD:-}" ]] && args+=("$POSEDB_OLD poses $mesh --json")
  args+=("$build/server/posedb poses $mesh --json")
done
hyperfine -N --warmup 3 --runs 20 --export-markdown "$build/poses-hyperfine.md" "${args[@]}"
"$build/bench/poses_benchmark" --mesh-dir="$meshes" --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true
