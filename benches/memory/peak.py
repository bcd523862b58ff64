#!/usr/bin/env python3
"""Peak memory of `tprf render` on a large image against the size of the .npz it writes.

The Cornell box at 256 x 256 pixels, 1000 bins, --max-bounces 8 (10 layers), lit by a 40 ns
rectangular pulse so that a few samples per pixel fill most bins (pages never written are never
resident). Runs each binary given (the first is the one under test; more are baselines) in turn,
`--reps` times, and prints each run's peak resident set (the child's ru_maxrss), the .npz size
and their ratio, then the medians.

    python3 benches/memory/peak.py [--reps 3] [--samples 4] [BINARY ...]

Needs about 9 GB of memory per run (17 GB for a binary from before issue 16 part 5) and 6.3 GB
of free disk in the output directory (--out, default: a temporary directory, removed after).
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def scene_text():
    with open(os.path.join(ROOT, "scenes", "cornell-box.json")) as f:
        doc = json.load(f)
    doc["eye"]["field_of_view"]["width"] = 256
    doc["eye"]["field_of_view"]["height"] = 256
    doc["eye"]["bins"]["count"] = 1000
    doc["lights"][0]["emission"] = {"type": "rect", "width_s": 4e-8}
    return json.dumps(doc, indent=1)


def run(binary, scene, out, samples):
    cmd = [binary, "render", scene, "--samples", str(samples), "--max-bounces", "8",
           "--memory-limit-mib", "20000", "-o", out]
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    err = proc.stderr.read().decode(errors="replace")
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{err}")
    size = os.path.getsize(out)
    os.remove(out)
    return usage.ru_maxrss * 1024, size, wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("binaries", nargs="*", default=[os.path.join(ROOT, "target", "release", "tprf")])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    work = args.out or tempfile.mkdtemp(prefix="tprf-peak-")
    try:
        scene = os.path.join(work, "cornell-256x256x1000.json")
        with open(scene, "w") as f:
            f.write(scene_text())
        results = {b: [] for b in args.binaries}
        for rep in range(args.reps):
            for b in args.binaries:
                peak, size, wall = run(b, scene, os.path.join(work, "out.npz"), args.samples)
                results[b].append((peak, size, wall))
                print(f"rep {rep} {b}: peak {peak / 1e9:.3f} GB, npz {size / 1e9:.3f} GB, "
                      f"ratio {peak / size:.3f}, wall {wall:.1f} s", flush=True)
        print("\nmedians:")
        for b, rs in results.items():
            ratio = statistics.median(p / s for p, s, _ in rs)
            peak = statistics.median(p for p, _, _ in rs)
            wall = statistics.median(w for _, _, w in rs)
            print(f"  {b}: peak {peak / 1e9:.3f} GB, peak / npz {ratio:.3f}, wall {wall:.1f} s")
    finally:
        if args.out is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
