"""Ray casting, one tprf binary against another (issue 16 part 2): callgrind instruction counts
and interleaved wall-clock medians on scenes/cornell-box.json and scenes/corner.json.

Usage: python3 benches/profile/ab.py BASE_TPRF NEW_TPRF [--reps N] [--threads T]

For each scene and binary:
1. `RAYON_NUM_THREADS=1 valgrind --tool=callgrind tprf render SCENE --samples S` (Cornell 64 spp,
   corner 65536 spp): the whole run's instructions and the inclusive counts of Bvh::closest and
   Bvh::occluded (repeatable for the same binary and input, whatever else the machine does).
   The two outputs are compared byte for byte.
2. N rounds of a normal render (all cores, or `--threads T`; Cornell 1024 spp, corner 4 194 304 spp), base then new
   in each round so that load drifts hit both alike; the medians of the renders' own
   `stats.wall_seconds`, their ratio new / base, and the median of each round's ratio.
   Machine- and load-dependent.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# scene, samples under callgrind, samples for the timed renders
SCENES = [("scenes/cornell-box.json", 64, 1024), ("scenes/corner.json", 65_536, 4_194_304)]
STAGES = [("closest", "tprf::geometry::bvh::Bvh::closest"), ("occluded", "tprf::geometry::bvh::Bvh::occluded")]


def callgrind(tprf, scene, samples, tmp, tag):
    out = os.path.join(tmp, f"cg.{tag}")
    npy = os.path.join(tmp, f"{tag}.npy")
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", tprf, "render",
                    os.path.join(ROOT, scene), "--samples", str(samples), "-o", npy],
                   env=env, capture_output=True, check=True)
    text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", out],
                          capture_output=True, text=True, check=True).stdout
    total = None
    stages = {}
    for line in text.splitlines():
        m = re.match(r"^\s*([\d,]+) \([^)]*\)\s+(.*)$", line)
        if not m:
            continue
        n = int(m.group(1).replace(",", ""))
        if "PROGRAM TOTALS" in m.group(2):
            total = n
        for label, fn in STAGES:
            if fn + " " in m.group(2) + " " or m.group(2).endswith(fn):
                stages[label] = max(stages.get(label, 0), n)
    return total, stages, open(npy, "rb").read()


def wall(tprf, scene, samples, tmp, threads):
    out = os.path.join(tmp, "w.json")
    extra = ["--threads", str(threads)] if threads else []
    subprocess.run([tprf, "render", os.path.join(ROOT, scene), "--samples", str(samples), "-o", out]
                   + extra, capture_output=True, check=True)
    return json.load(open(out))["stats"]["wall_seconds"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("base")
    p.add_argument("new")
    p.add_argument("--reps", type=int, default=7)
    p.add_argument("--threads", type=int, default=0, help="threads of the timed renders (0: all)")
    a = p.parse_args()
    for b in (a.base, a.new):
        if not os.access(b, os.X_OK):
            sys.exit(f"ab: {b} is not an executable")
    with tempfile.TemporaryDirectory() as tmp:
        for scene, counted, timed in SCENES:
            base = callgrind(a.base, scene, counted, tmp, "base")
            new = callgrind(a.new, scene, counted, tmp, "new")
            print(f"### {scene}")
            print(f"callgrind at {counted} spp, one thread: all {base[0]:,} -> {new[0]:,} "
                  f"({new[0] / base[0]:.3f}x)")
            for label, _ in STAGES:
                nb, nn = base[1].get(label, 0), new[1].get(label, 0)
                print(f"  Bvh::{label} inclusive: {nb:,} -> {nn:,} ({nn / nb:.3f}x)" if nb else
                      f"  Bvh::{label}: not found")
            print(f"  outputs byte-identical: {base[2] == new[2]}")
            times = {"base": [], "new": []}
            for _ in range(a.reps):
                times["base"].append(wall(a.base, scene, timed, tmp, a.threads))
                times["new"].append(wall(a.new, scene, timed, tmp, a.threads))
            mb, mn = statistics.median(times["base"]), statistics.median(times["new"])
            paired = statistics.median(n / b for b, n in zip(times["base"], times["new"]))
            print(f"wall clock at {timed} spp, {a.threads or 'all'} thread(s), {a.reps} interleaved rounds: median "
                  f"{mb:.3f} s -> {mn:.3f} s ({mn / mb:.3f}x; median of the rounds' own ratios "
                  f"{paired:.3f}x); base {sorted(times['base'])}, "
                  f"new {sorted(times['new'])}")
            print()


if __name__ == "__main__":
    main()
