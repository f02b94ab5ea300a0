# Shared by the HTTP benchmarks: a real `posedb serve` on a temporary database. Source it
# after setting $build; it sets $dir (removed at exit), $pid, $port and $base.

dir="$(mktemp -d)"
trap 'kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; rm -rf "$dir"' EXIT
"$build/server/posedb" serve --db "$dir/db.sqlite" --port 0 > "$dir/out" 2> "$dir/log" &
pid=$!
for _ in $(seq 100); do grep -q listening "$dir/out" 2>/dev/null && break; sleep 0.1; done
port="$(sed -E 's/.*:([0-9]+)$/\1/' "$dir/out")"
base="http://127.0.0.1:$port"

# upload_ready FILE: uploads the part, waits (up to 30 s) until its poses are ready and prints
# the model's id.
upload_ready() {
  local model
  model="$(curl -s --data-binary @"$1" "$base/v1/models?name=bench" |
           sed -E 's/.*"model":\{"id":"([^"]+)".*/\1/')"
  for _ in $(seq 300); do
    curl -s "$base/v1/models/$model" | grep -q '"status":"ready"' && break
    sleep 0.1
  done
  echo "$model"
}

# prepare_match: camera cell-1 (0.25 mm/px), a 640 x 480 PNG frame of the L bracket in
# $dir/frame.png and a wrk script posting it in $dir/post.lua. Needs match_benchmark built.
prepare_match() {
  curl -s -o /dev/null -X POST "$base/v1/cameras" \
    -d '{"id":"cell-1","name":"load","mm_per_px":0.25,"origin_px":[320,240]}'
  "$build/bench/match_benchmark" --write-frame "$dir/frame.png" >/dev/null
  cat > "$dir/post.lua" <<LUA
wrk.method = "POST"
wrk.headers["Content-Type"] = "image/png"
local f = io.open("$dir/frame.png", "rb")
wrk.body = f:read("*a")
f:close()
LUA
}
