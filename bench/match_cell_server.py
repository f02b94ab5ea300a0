#!/usr/bin/env python3
"""The cell scenes of match_scene_benchmark through a real server (issue 15, "Match time ...
as the server's own timing_ms.total"): one camera per saved frame (its lens, pose and empty
table), every frame POSTed as PNG, JPEG and raw gray on one keep-alive connection, as a cell
PC would send it. The first answer of each frame is a warm-up (the camera's first match); the
next REPEAT are measured. Prints, per camera tilt and frame format, the p50 / p99 of the
server's timing_ms (read, decode, total) and how many true parts were answered with the right
model within 5 mm of where they lie.
Usage: bench/match_cell_server.py PORT DIR MODEL_IDS REPEAT [QUERY]
  DIR: match_scene_benchmark --save DIR; MODEL_IDS: comma-separated, model_K's id at place K;
  QUERY: extra query parameters for /v1/match (for example outline=0).
"""
import glob
import http.client
import json
import math
import os
import sys

port, folder, ids, repeat = int(sys.argv[1]), sys.argv[2], sys.argv[3].split(","), int(sys.argv[4])
extra = sys.argv[5] if len(sys.argv) > 5 else ""
connection = http.client.HTTPConnection("127.0.0.1", port)


def call(method, path, body, content_type="application/octet-stream"):
    connection.request(method, path, body=body, headers={"Content-Type": content_type})
    reply = connection.getresponse()
    data = reply.read()
    if reply.status >= 300:
        sys.exit(f"{method} {path}: {reply.status} {data[:300]!r}")
    return json.loads(data) if data else None


def truth_of(base):
    parts = []
    for line in open(base + ".truth"):
        model, x, y = line.split()
        parts.append((ids[int(model)], float(x), float(y)))
    return parts


def found(parts, answer):
    n = 0
    for model, x, y in parts:
        n += any(p["model_id"] == model and math.hypot(p["x_mm"] - x, p["y_mm"] - y) < 5
                 for p in answer["parts"])
    return n


def percentile(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, max(0, math.ceil(q * len(v)) - 1))] if v else 0.0


formats = [("png", "image/png", ""), ("jpg", "image/jpeg", ""),
           ("gray", "application/octet-stream", "&width=1280&height=960")]
tags = {os.path.basename(f).split("_")[0] for f in glob.glob(folder + "/tilt*.truth")}
for tag in sorted(tags, key=lambda t: int(t[len("tilt"):])):
    timings = {name: [] for name, _, _ in formats}
    hits = {name: 0 for name, _, _ in formats}
    parts_total = 0
    frames = sorted(glob.glob(f"{folder}/{tag}_*.truth"),
                    key=lambda f: int(f.rsplit("_", 1)[1].split(".")[0]))
    for truth_file in frames:
        base = truth_file[: -len(".truth")]
        camera = "c" + os.path.basename(base).replace(".", "_")
        body = json.load(open(base + ".camera.json"))
        body.update({"id": camera, "name": camera})
        call("PUT", f"/v1/cameras/{camera}", json.dumps(body), "application/json")
        call("PUT", f"/v1/cameras/{camera}/background", open(base + ".table.png", "rb").read(),
             "image/png")
        parts = truth_of(base)
        parts_total += len(parts)
        for name, content_type, query in formats:
            frame = open(f"{base}.{name}", "rb").read()
            path = f"/v1/match?camera={camera}{query}" + (f"&{extra}" if extra else "")
            call("POST", path, frame, content_type)  # warm-up
            for r in range(repeat):
                answer = call("POST", path, frame, content_type)
                timings[name].append(answer["timing_ms"])
                if r == 0:
                    hits[name] += found(parts, answer)
    print(f"{tag}: {len(frames)} frames, {parts_total} parts, {repeat} timed matches per frame "
          f"and format" + (f", {extra}" if extra else ""))
    print("| format | read p50 / p99 | decode p50 / p99 | total p50 / p99 (ms) | found (right model, < 5 mm) |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, _, _ in formats:
        t = timings[name]
        cells = [f"{percentile([x[k] for x in t], 0.5):.1f} / {percentile([x[k] for x in t], 0.99):.1f}"
                 for k in ("read", "decode", "total")]
        print(f"| {name} | {' | '.join(cells)} | {hits[name]} / {parts_total} |")
    print()
