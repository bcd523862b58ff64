#!/usr/bin/env python3
"""Time `tprf render --method cells` on the cases of issue 16 part 3 with two binaries, runs
interleaved (base, new, base, new, ...), and print the medians and their ratio.

  python3 tools/bench_cells_effort.py BASE_TPRF NEW_TPRF [--reps 7] [--regions]

Each time is the render's own wall time as `tprf render` prints it ("time ... s wall"), so the
scene load and the output write are outside it; the process's whole time (start to exit, as the
caller sees it: `time.perf_counter` around the run) is printed beside it. The cases: the TMF8820 plane at the defaults,
the corner with --max-bounces 1, and the corner with its window cut to 1.40 m (no light
scattered twice arrives before 1.414 m). With --regions, only the two rooms joined by a doorway
(scenes/two-rooms.json, visibility by its declared regions) at --cell-size 0.25 --max-bounces 1,
and the time of its links phase (the one the regions serve) beside the render's.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def corner_to_1_40_m(folder):
    with open(os.path.join(REPO, "scenes", "corner.json")) as f:
        scene = json.load(f)
    scene["eye"]["bins"] = {"start_m": 0.0, "width_m": 0.01, "count": 140}
    path = os.path.join(folder, "corner-to-1.40m.json")
    with open(path, "w") as f:
        json.dump(scene, f)
    return path


def wall_seconds(binary, args, output):
    """The render's own wall time and the whole process's, seconds."""
    start = time.perf_counter()
    out = subprocess.run(
        [binary, "render", "--method", "cells", *args, "-o", output],
        capture_output=True,
        text=True,
        check=True,
    )
    whole = time.perf_counter() - start
    m = re.search(r"^time\s+([0-9.]+) s wall", out.stdout + out.stderr, re.M)
    if not m:
        raise SystemExit(f"no wall time in the output of {binary} {args}:\n{out.stderr}")
    links = re.search(r"^phases\s.*\blinks ([0-9.]+) s", out.stdout + out.stderr, re.M)
    return float(m.group(1)), whole, float(links.group(1)) if links else float("nan")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("base")
    p.add_argument("new")
    p.add_argument("--reps", type=int, default=7)
    p.add_argument("--regions", action="store_true")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        cases = [
            ("tmf8820-plane, defaults", [os.path.join(REPO, "scenes", "tmf8820-plane.json")]),
            (
                "corner, --max-bounces 1",
                [os.path.join(REPO, "scenes", "corner.json"), "--max-bounces", "1"],
            ),
            ("corner to 1.40 m, defaults", [corner_to_1_40_m(folder)]),
        ]
        if a.regions:
            two_rooms = os.path.join(REPO, "scenes", "two-rooms.json")
            cases = [
                (
                    "two-rooms, --cell-size 0.25 --max-bounces 1",
                    [two_rooms, "--cell-size", "0.25", "--max-bounces", "1"],
                )
            ]
        print(
            "| case | base median s | new median s | new / base "
            "| whole process: base, new median s | new / base "
            "| links phase: base, new median s | new / base |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for name, args in cases:
            times = {"base": [], "new": []}
            for _ in range(a.reps):
                for which in ("base", "new"):
                    binary = a.base if which == "base" else a.new
                    times[which].append(
                        wall_seconds(binary, args, os.path.join(folder, "out.json"))
                    )
            med = {
                k: [statistics.median(t[i] for t in v) for i in (0, 1, 2)] for k, v in times.items()
            }
            (b, bw, bl), (n, nw, nl) = med["base"], med["new"]
            links = f"{bl:.3f}, {nl:.3f} | {nl / bl:.3f}" if bl == bl and bl > 0 else "- | -"
            print(
                f"| {name} | {b:.3f} | {n:.3f} | {n / b:.3f} | {bw:.3f}, {nw:.3f} | {nw / bw:.3f} "
                f"| {links} |"
            )


if __name__ == "__main__":
    main()
