#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (in build-fuzz) and runs each for SECONDS (default
# 30) on a seed corpus made from real files and requests. Prints executions and findings.
# Usage: fuzz/run.sh [seconds] [target...]
#   (targets: fuzz_mesh_parse fuzz_http_request fuzz_frame_decode)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-30}"
shift || true
targets=("${@:-fuzz_mesh_parse fuzz_http_request fuzz_frame_decode}")
build="${POSEDB_FUZZ_BUILD_DIR:-$root/build-fuzz}"
command -v clang++ >/dev/null || { echo "needs clang (apt-get install clang)" >&2; exit 1; }
if [[ ! -f "$build/build.ninja" ]]; then
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DPOSEDB_FUZZ=ON \
    -DPOSEDB_BUILD_TESTS=OFF -DPOSEDB_BUILD_BENCH=OFF -DPOSEDB_WERROR=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
fi
cmake --build "$build" -j "$(nproc)" --target ${targets[*]} >/dev/null

work="$(mktemp -d)"
mkdir -p "$root/fuzz/findings"
trap 'rm -rf "$work"' EXIT
# Seeds: the first byte of a mesh seed selects the format hint and the readers (see
# fuzz_mesh_parse.cc).
mkdir -p "$work/mesh" "$work/http" "$work/frame"
cp "$root"/fuzz/seeds/frames/*.{png,jpg,pgm,ppm} "$work/frame/"
meshes="$root/tests/data/meshes"
i=0
for pair in "0:debian-cgal-data/sphere.stl" "0:debian-openscad-testdata/stl/toomanyvertices.stl" \
            "1:debian-assimp-testmodels/OBJ/box.obj" "2:debian-assimp-testmodels/PLY/cube.ply" \
            "3:debian-cgal-data/corner.off" "4:debian-assimp-testmodels/glTF2/BoxTextured-glTF/BoxTextured.gltf" \
            "5:debian-assimp-testmodels/glTF2/BoxTextured-glTF-Binary/BoxTextured.glb" \
            "6:3mf-consortium-samples/core_box.3mf" "6:3mf-consortium-samples/MUSTPASS_Components.3mf" \
            "0:converted-formats/lbracket.ascii.stl" "1:converted-formats/lbracket.obj" \
            "2:debian-cgal-data/sphere.ply" \
            "9:converted-formats/lbracket.obj" "10:debian-assimp-testmodels/PLY/cube_binary.ply" \
            "7:../cad/xr2-ct-214_nut.stp" "7:../cad/OCC8842_cylinder_CATIA.igs"; do
  hint="${pair%%:*}" file="$meshes/${pair#*:}"
  [[ -f "$file" ]] || { echo "missing fuzz seed $file" >&2; exit 1; }
  { printf "\\x$(printf %02x "$hint")"; head -c 20000 "$file"; } > "$work/mesh/seed$((i++))"
done
printf 'GET /v1/models?limit=5 HTTP/1.1\r\nHost: x\r\n\r\n' > "$work/http/get"
printf 'POST /v1/models?name=a&unit=mm HTTP/1.1\r\nHost: x\r\nContent-Length: 84\r\n\r\n%084d' 0 > "$work/http/post"
printf 'POST /v1/keys HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n' > "$work/http/chunked"
printf 'GET /v1/models/m_1/poses/0/image.png?kind=mask HTTP/1.1\r\nRange: bytes=0-1\r\n\r\n' > "$work/http/range"
printf 'DELETE /v1/jobs/j_1 HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\n\r\nabcGET / HTTP/1.1\r\n\r\n' > "$work/http/smuggle"

# A copy, so that a rebuild of build/ during the run cannot swap the binary under the replay.
cp "${POSEDB_BINARY:-$root/build/server/posedb}" "$work/posedb"
export POSEDB_BINARY="$work/posedb"
status=0
for target in ${targets[*]}; do
  corpus="$work/mesh"
  [[ "$target" == fuzz_http_request ]] && corpus="$work/http"
  [[ "$target" == fuzz_frame_decode ]] && corpus="$work/frame"
  findings="$root/fuzz/findings/$target"
  mkdir -p "$findings"
  echo "== $target, $seconds s"
  # -fork: keep going after a crash or hang, collecting each input; assimp 5.2.5 crashes and
  # hangs on many malformed files, and posedb must contain them, not avoid them.
  "$build/fuzz/$target" "$corpus" -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
    -max_total_time="$seconds" -max_len=65536 -timeout=20 -rss_limit_mb=4096 -detect_leaks=0 \
    -artifact_prefix="$findings/" > "$work/$target.log" 2>&1 || true
  grep -E "^#[0-9]+: cov|exec/s" "$work/$target.log" | tail -1
  runs=$(grep -oE "^#[0-9]+" "$work/$target.log" | tail -1 | tr -d '#')
  found=$(find "$findings" -type f | wc -l)
  echo "executions: ${runs:-0}   inputs that crashed or hung the in-process target: $found"
done

# Every mesh input that crashed or hung the parser in-process must be contained by posedb:
# parsed in its child process, answered with one error line, never a crash of posedb itself.
hints=(stl obj ply off gltf glb 3mf "")
uncontained=0
for input in "$root"/fuzz/findings/fuzz_mesh_parse/*; do
  [[ -f "$input" ]] || continue
  first="$(od -An -tu1 -N1 "$input" | tr -d ' ')"
  hint="${hints[$(( ${first:-0} % ${#hints[@]} ))]}"
  tail -c +2 "$input" > "$work/replay"
  set +e
  timeout 200 "$POSEDB_BINARY" poses "$work/replay" ${hint:+--format "$hint"} --json \
    > /dev/null 2> "$work/replay.err"
  code=$?
  set -e
  if (( code != 0 && code != 1 )) || (( code == 1 && $(wc -l < "$work/replay.err") != 1 )); then
    echo "UNCONTAINED: $input (exit $code)"; uncontained=$((uncontained + 1))
  fi
done
echo "crashing or hanging inputs replayed through posedb: uncontained $uncontained"
(( uncontained == 0 )) || status=1
# The HTTP and frame targets' findings are posedb's own code: any is a failure.
for target in fuzz_http_request fuzz_frame_decode; do
  if [[ -n "$(find "$root/fuzz/findings/$target" -type f 2>/dev/null)" ]]; then
    echo "$target findings:"; find "$root/fuzz/findings/$target" -type f; status=1
  fi
done
exit $status
