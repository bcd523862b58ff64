"""Where the path tracer's time goes (issue 16 part 2): rays per second, and each stage's share
of the instructions, on scenes/corner.json and scenes/cornell-box.json.

Usage: python3 benches/profile/stages.py [--quick]

Needs `cargo build --release` (target/release/tprf, built with debug info as Cargo.toml's
release profile has it) and valgrind (Debian's package). Two measurements per scene:
1. Rays per second: a normal render (all cores) written as JSON, whose `stats` give the eye
   and scattering rays, the shadow rays and the wall time. Machine- and load-dependent.
2. Stage shares: the same render on one thread under `valgrind --tool=callgrind`, which counts
   instructions (repeatable for the same binary and input, whatever else the machine does);
   each stage's inclusive count over the render's. Inlined code is counted where it was
   inlined: the per-sample work of `trace` (binning, shading, sampling directions) is what is
   left after the named stages.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TPRF = os.path.join(ROOT, "target", "release", "tprf")

# scene, samples for the timed render, samples under callgrind
RUNS = [("scenes/corner.json", 4_194_304, 262_144), ("scenes/cornell-box.json", 1024, 64)]
QUICK = [("scenes/corner.json", 262_144, 65_536), ("scenes/cornell-box.json", 64, 16)]

STAGES = [
    ("closest-hit rays (BVH + tests)", "tprf::geometry::bvh::Bvh::closest"),
    ("shadow rays (BVH + tests)", "tprf::geometry::bvh::Bvh::occluded"),
    ("stratified numbers (Sobol pairs)", "tprf::render::path_sampler::PathSampler::pair"),
    ("batch sequences (keys)", "tprf::render::path_sampler::Sampler::batch_keys"),
    ("sin/cos (directions)", "__sincos_fma"),
]


def need(ok, what):
    if not ok:
        sys.exit(f"stages: {what}")


def inclusive_counts(out_file):
    text = subprocess.run(
        ["callgrind_annotate", "--inclusive=yes", "--threshold=100", out_file],
        capture_output=True, text=True, check=True,
    ).stdout
    counts = {}
    for line in text.splitlines():
        m = re.match(r"^\s*([\d,]+) \([^)]*\)\s+(.*)$", line)
        if not m:
            continue
        n = int(m.group(1).replace(",", ""))
        rest = m.group(2)
        name = rest.split(" [")[0]
        name = name.split(":", 1)[1] if ":" in name else name
        counts[name] = max(counts.get(name, 0), n)
    return counts


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    a = p.parse_args()
    need(os.access(TPRF, os.X_OK), f"{TPRF} is missing: run `cargo build --release` first")
    need(subprocess.run(["which", "valgrind"], capture_output=True).returncode == 0,
         "valgrind is missing: `apt-get install valgrind`")
    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        for scene, timed, counted in QUICK if a.quick else RUNS:
            out = os.path.join(tmp, "r.json")
            subprocess.run([TPRF, "render", os.path.join(ROOT, scene), "--samples", str(timed), "-o", out],
                           capture_output=True, check=True)
            stats = json.load(open(out))["stats"]
            rays = stats["rays"] + stats["shadow_rays"]
            rate = rays / stats["wall_seconds"]
            cg = os.path.join(tmp, "cg.out")
            subprocess.run(
                ["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}", TPRF, "render",
                 os.path.join(ROOT, scene), "--samples", str(counted), "--threads", "1",
                 "-o", os.path.join(tmp, "c.npy")],
                capture_output=True, check=True,
            )
            counts = inclusive_counts(cg)
            total = counts.get("tprf::render::path::render")
            need(total, "callgrind's output names no tprf::render::path::render")
            lines += [
                f"### {scene}",
                "",
                f"Rays: {rays:.4g} ({stats['rays']:.4g} closest-hit, {stats['shadow_rays']:.4g} shadow) in "
                f"{stats['wall_seconds']:.3f} s at {timed} spp on {os.cpu_count()} cores: {rate:.3g} rays/s "
                f"({rays / stats['paths']:.2f} per path).",
                "",
                f"Instructions on one thread at {counted} spp (callgrind): {total:,} in the render, "
                f"{total / (stats['paths'] * counted / timed):.0f} per path.",
                "",
                "| stage | share of the render's instructions |",
                "| --- | ---: |",
            ]
            named = 0
            for label, fn in STAGES:
                n = counts.get(fn, 0)
                named += n
                lines.append(f"| {label} | {100 * n / total:.1f}% |")
            lines.append(f"| the rest: tracing, shading, binning, reduction | {100 * (total - named) / total:.1f}% |")
            lines.append("")
    text = "\n".join(lines)
    print(text)


if __name__ == "__main__":
    main()
