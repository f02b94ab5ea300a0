#!/usr/bin/env python3
"""Medians of `posedb poses MESH --json` for one or two binaries, interleaved run by run in one
session (for machines without hyperfine): the process's wall time and the `timing_ms` it
reports (load: parse, weld and topology in the sandbox child; total), and the CPU time (user +
system) of the process and its parse child. Prints a markdown table with the new / old ratio
of each median.

Usage: bench/poses_medians.py --runs N [--quasi-static] [--old OLD_POSEDB] NEW_POSEDB MESH...
(--quasi-static: `--probability quasi-static`, the geometry alone without the landing
estimate, whose simulated drops run until a time budget and so would swamp the figures)
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import time


def children_cpu_s():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(binary, mesh, extra):
    cpu_before = children_cpu_s()
    start = time.perf_counter()
    out = subprocess.run([binary, "poses", mesh, "--json"] + extra, check=True,
                         capture_output=True)
    wall_ms = (time.perf_counter() - start) * 1000.0
    cpu_ms = (children_cpu_s() - cpu_before) * 1000.0
    timing = json.loads(out.stdout)["timing_ms"]
    return wall_ms, timing["load"], timing["total"], cpu_ms


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--quasi-static", action="store_true")
    parser.add_argument("--old")
    parser.add_argument("new")
    parser.add_argument("meshes", nargs="+")
    args = parser.parse_args()
    binaries = ([("old", args.old)] if args.old else []) + [("new", args.new)]
    extra = ["--probability", "quasi-static"] if args.quasi_static else []
    print("| mesh | binary | wall (ms) | load (ms) | total (ms) | CPU, user + system (ms) |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for mesh in args.meshes:
        samples = {name: [] for name, _ in binaries}
        for name, binary in binaries:
            run_once(binary, mesh, extra)  # warm-up
        for _ in range(args.runs):
            for name, binary in binaries:
                samples[name].append(run_once(binary, mesh, extra))
        medians = {
            name: [statistics.median(s[i] for s in runs) for i in range(4)]
            for name, runs in samples.items()
        }
        for name, _ in binaries:
            wall, load, total, cpu = medians[name]
            print(f"| {os.path.basename(mesh)} | {name} | {wall:.1f} | {load:.1f} | {total:.1f} | "
                  f"{cpu:.1f} |")
        if args.old:
            ratio = [n / o for n, o in zip(medians["new"], medians["old"])]
            print(f"| {os.path.basename(mesh)} | new / old | {ratio[0]:.2f} | {ratio[1]:.2f} | "
                  f"{ratio[2]:.2f} | {ratio[3]:.2f} |")


if __name__ == "__main__":
    main()
