#!/usr/bin/env python3
"""Medians of `posedb poses MESH --json` for one or two binaries, interleaved run by run in one
session (for machines without hyperfine): the process's wall time and the `timing_ms` it
reports (load: parse, weld and topology in the sandbox child; total). Prints a markdown table
with the new / old ratio of each median.

Usage: bench/poses_medians.py --runs N [--old OLD_POSEDB] NEW_POSEDB MESH...
"""
import argparse
import json
import os
import statistics
import subprocess
import time


def run_once(binary, mesh):
    start = time.perf_counter()
    out = subprocess.run([binary, "poses", mesh, "--json"], check=True, capture_output=True)
    wall_ms = (time.perf_counter() - start) * 1000.0
    timing = json.loads(out.stdout)["timing_ms"]
    return wall_ms, timing["load"], timing["total"]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--old")
    parser.add_argument("new")
    parser.add_argument("meshes", nargs="+")
    args = parser.parse_args()
    binaries = ([("old", args.old)] if args.old else []) + [("new", args.new)]
    print("| mesh | binary | wall (ms) | load (ms) | total (ms) |")
    print("| --- | --- | ---: | ---: | ---: |")
    for mesh in args.meshes:
        samples = {name: [] for name, _ in binaries}
        for name, binary in binaries:
            run_once(binary, mesh)  # warm-up
        for _ in range(args.runs):
            for name, binary in binaries:
                samples[name].append(run_once(binary, mesh))
        medians = {
            name: [statistics.median(s[i] for s in runs) for i in range(3)]
            for name, runs in samples.items()
        }
        for name, _ in binaries:
            wall, load, total = medians[name]
            print(f"| {os.path.basename(mesh)} | {name} | {wall:.1f} | {load:.1f} | {total:.1f} |")
        if args.old:
            ratio = [n / o for n, o in zip(medians["new"], medians["old"])]
            print(f"| {os.path.basename(mesh)} | new / old | {ratio[0]:.2f} | {ratio[1]:.2f} | "
                  f"{ratio[2]:.2f} |")


if __name__ == "__main__":
    main()
