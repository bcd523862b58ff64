"""The race: tprf's path tracer against mitransient at equal error, on scenes/corner.json and
scenes/cornell-box.json (issue 16). Installs nothing.

Usage: python3 benches/race/race.py [--quick] [--cells] [--reps N] [--scenes corner,cornell]
       [--samplers sobol,independent] [--out FILE.md]

Needs: `cargo build --release` (target/release/tprf), `pip install mitsuba mitransient numpy`,
and on a CPU-only machine `apt-get install libllvm19` (docs/peer-renderer.md); it stops and says
so when one is missing.

For each scene:
1. A ladder of samples per pixel, each rung rendered twice (two seeds) by every contestant
   (tprf with each of `--samplers`, default its stratified `sobol` and plain `independent`
   samplers, and mitransient), in interleaved order (the order rotates from rung to rung and
   repeat to repeat) so a busy machine slows all alike; `--reps` repeats, medians.
2. Error of one render: the relative L1 difference of the rung's two independent renders,
   sum |a - b| / sum |(a + b) / 2| over every (pixel, bin), divided by sqrt 2 (two unbiased
   renders with independent, near-Gaussian per-bin errors differ by sqrt 2 times the error of
   either). This measures noise with no reference's own noise in it; bias is checked apart:
3. The bias check: at the top rung, each renderer's pooled renders against the other's, their
   relative L1 difference beside what their noise alone would give; a difference well above it
   is a bias of one of them (or a convention the two scenes do not share).
4. Times: tprf's whole process (`tprf render ... -o X.npy`); mitransient's warm render (kernels
   compiled by a one-sample render first, timed inside its process) and its whole process
   (Python start to exit: at a target, its warm time plus the median of what its runs spent
   outside the render). Time to a target error: the rungs' (time, error) joined on log-log
   axes, read at the target; outside the ladder, from the nearest end rung at Monte Carlo's
   rate, error as 1 / sqrt(time) (marked "extrapolated"); the ratio is tprf's time over
   mitransient's.
5. With --cells, the cells solver (deterministic) at a ladder of cell sizes and eye grids: its
   error against the path contestants' top-rung renders pooled (the reference's own noise
   stated), on the corner the whole result, on the Cornell box the image-summed profile; the
   time of the cheapest setting reaching each target against mitransient's time to it (by the
   same measure), and the first bin with energy beside the reference's.
Writes a Markdown table (default benches/race/results.md) and prints it."""
import argparse
import os
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TPRF = os.path.join(ROOT, "target", "release", "tprf")
MT = os.path.join(ROOT, "benches", "race", "mt_render.py")

# The cells solver's ladder per scene, (cell size m, eye grid), cheapest first, and the error it
# is judged by: the whole result, or the image-summed profile (issue 16's Cornell target).
CELLS = {
    "corner": ([(1.0, 4), (0.5, 8), (0.25, 16), (0.125, 32)], [(1.0, 4), (0.5, 8)], [0.01, 0.001], "image"),
    "cornell": ([(0.5, 2), (0.25, 4), (0.125, 8)], [(0.5, 2)], [0.01], "profile"),
}

SCENES = {
    # name: (tprf scene, ladder, quick ladder, targets)
    "corner": (
        "scenes/corner.json",
        [65536, 262144, 1048576, 4194304, 16777216],
        [65536, 262144, 1048576],
        [0.01, 0.001],
    ),
    "cornell": (
        "scenes/cornell-box.json",
        [64, 256, 1024, 4096],
        [64, 256],
        ["mt@4096"],
    ),
}


def need(ok, what):
    if not ok:
        sys.exit(f"race: {what}")


def check_tools():
    need(os.access(TPRF, os.X_OK), f"{TPRF} is missing: run `cargo build --release` first")
    probe = subprocess.run(
        [sys.executable, "-c", "import mitsuba as mi; mi.set_variant('llvm_ad_mono'); import mitransient"],
        capture_output=True,
        text=True,
    )
    need(
        probe.returncode == 0,
        "mitransient does not load: `pip install mitsuba mitransient numpy` and, without a GPU, "
        f"`apt-get install libllvm19` (docs/peer-renderer.md)\n{probe.stderr.strip()[-600:]}",
    )


def run_tprf(scene, spp, seed, out, sampler):
    started = time.perf_counter()
    r = subprocess.run(
        [TPRF, "render", os.path.join(ROOT, scene), "--samples", str(spp), "--seed", str(seed),
         "--sampler", sampler, "-o", out],
        capture_output=True,
        text=True,
    )
    whole = time.perf_counter() - started
    need(r.returncode == 0, f"tprf render failed:\n{r.stderr}")
    return whole, np.load(out).astype(np.float64)


def run_cells(scene, cell_size, eye_grid, out):
    started = time.perf_counter()
    r = subprocess.run(
        [TPRF, "render", os.path.join(ROOT, scene), "--method", "cells", "--cell-size", str(cell_size),
         "--eye-grid", str(eye_grid), "-o", out],
        capture_output=True,
        text=True,
    )
    whole = time.perf_counter() - started
    need(r.returncode == 0, f"tprf render --method cells failed:\n{r.stderr}")
    return whole, np.load(out).astype(np.float64)


def profile(img):
    """The image-summed time profile: every pixel's bins added."""
    return img.reshape(-1, img.shape[-1]).sum(axis=0)


def run_mt(name, spp, seed, out):
    started = time.perf_counter()
    r = subprocess.run([sys.executable, MT, name, str(spp), str(seed), out], capture_output=True, text=True)
    whole = time.perf_counter() - started
    need(r.returncode == 0, f"mitransient render failed:\n{r.stderr[-2000:]}")
    warm = float(next(l.split()[1] for l in r.stdout.splitlines() if l.startswith("warm_s")))
    return warm, whole, np.load(out)


def time_at(points, target):
    """Time at which the (time, error) curve reaches `target`, log-log between rungs; outside
    the ladder, from the nearest end rung at Monte Carlo's rate (error as 1 / sqrt(time))."""
    pts = sorted(points)
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        if (e0 - target) * (e1 - target) <= 0 and e0 != e1:
            f = (np.log(target) - np.log(e0)) / (np.log(e1) - np.log(e0))
            return float(np.exp(np.log(t0) + f * (np.log(t1) - np.log(t0)))), False
    t, e = pts[-1] if target < pts[-1][1] else pts[0]
    return float(t * (e / target) ** 2), True


def race(name, quick, reps, samplers, tmp, cells):
    scene, ladder, quick_ladder, targets = SCENES[name]
    ladder = quick_ladder if quick else ladder
    tprfs = [f"tprf {sampler}" for sampler in samplers]
    contestants = tprfs + ["mt"]
    # Per rung and contestant: times (for mitransient its warm and whole) and pair errors.
    rows = {
        spp: {k: [] for k in tprfs + ["mt", "mt_whole"] + [f"{e} {c}" for c in contestants for e in "ep"]}
        for spp in ladder
    }
    top = {}
    for rep in range(reps):
        for i, spp in enumerate(ladder):
            # Each rung's contestants in a rotated order, so none always runs first.
            shift = (rep + i) % len(contestants)
            order = contestants[shift:] + contestants[:shift]
            for who in order:
                images = []
                for half in range(2):
                    seed = 10_000 * rep + 100 * i + half
                    out = os.path.join(tmp, f"run{half}.npy")
                    if who == "mt":
                        warm, whole, img = run_mt(name, spp, seed, out)
                        rows[spp]["mt"].append(warm)
                        rows[spp]["mt_whole"].append(whole)
                    else:
                        t, img = run_tprf(scene, spp, seed, out, who.split()[1])
                        rows[spp][who].append(t)
                    images.append(img)
                a, b = images
                rows[spp][f"e {who}"].append(pair_error(a, b))
                rows[spp][f"p {who}"].append(pair_error(profile(a), profile(b)))
                if rep == 0 and spp == ladder[-1]:
                    top[who] = 0.5 * (a + b)
            print(f"[{name}] rep {rep + 1}/{reps} spp {spp} done", flush=True)
    med = {spp: {k: statistics.median(v) for k, v in r.items()} for spp, r in rows.items()}
    last = med[ladder[-1]]
    lines = [f"### {name} ({scene})", ""]
    for who in tprfs:
        # Pooled pairs err by 1/sqrt 2 of one render each; their difference by the root sum square.
        expected = np.hypot(last[f"e {who}"], last["e mt"]) / np.sqrt(2)
        between = 0.5 * (top[who] + top["mt"])
        bias = float(np.abs(top[who] - top["mt"]).sum() / np.abs(between).sum())
        lines.append(
            f"Bias check at {ladder[-1]} samples per pixel: {who}'s two renders pooled against "
            f"mitransient's differ by {100 * bias:.3f}% (relative L1); their noise alone would give "
            f"about {100 * expected:.3f}%. Window totals: {who} {top[who].sum():.5g}, mitransient "
            f"{top['mt'].sum():.5g}."
        )
        lines.append("")
    head = "| spp | " + " | ".join(f"{w} s | {w} error" for w in tprfs) + " | mitransient warm s | whole s | mitransient error |"
    lines += [head, "|" + " ---: |" * (2 * len(tprfs) + 4)]
    for spp in ladder:
        m = med[spp]
        cells = " | ".join(f"{m[w]:.3f} | {100 * m['e ' + w]:.3f}%" for w in tprfs)
        lines.append(f"| {spp} | {cells} | {m['mt']:.3f} | {m['mt_whole']:.3f} | {100 * m['e mt']:.3f}% |")
    # mitransient's whole process: its warm render plus what it spends outside it (Python,
    # imports, the scene, compiling), the median over every run.
    startup = statistics.median(w - r for spp in ladder for w, r in zip(rows[spp]["mt_whole"], rows[spp]["mt"]))
    lines += [
        "",
        f"Time to a target error (mitransient's whole process: its warm time plus {startup:.2f} s, the "
        "median of what its runs spent outside the render):",
        "",
        "| target error | contestant | s | ratio to mitransient warm | ratio to mitransient whole |",
        "| --- | --- | ---: | ---: | ---: |",
    ]
    mark = lambda x: " (extrapolated)" if x else ""
    curve = lambda who: [(med[s][who], med[s]["e " + who]) for s in ladder]
    for target in targets:
        if target == "mt@4096":
            spp = 4096 if 4096 in med else ladder[-1]
            target, shown = med[spp]["e mt"], f"mitransient's at {spp} spp"
        else:
            shown = f"{100 * target:g}%"
        b, xb = time_at(curve("mt"), target)
        lines.append(f"| {shown} ({100 * target:.3f}%) | mitransient warm | {b:.3f}{mark(xb)} | | |")
        for who in tprfs:
            a, xa = time_at(curve(who), target)
            lines.append(f"| | {who} | {a:.3f}{mark(xa)} | {a / b:.2f} | {a / (b + startup):.2f} |")
    if cells:
        lines += ["", race_cells(name, quick, reps, tmp, top, med, ladder, startup)]
    return "\n".join(lines)


def race_cells(name, quick, reps, tmp, top, med, ladder, startup):
    """The cells solver against the same mitransient runs. Its results are deterministic, so
    its error is its distance to a reference: the path contestants' top-rung renders pooled
    (each contestant's pair equally weighted), whose own noise is stated beside it."""
    scene = SCENES[name][0]
    settings, quick_settings, targets, metric = CELLS[name]
    settings = quick_settings if quick else settings
    measure = (lambda x: x) if metric == "image" else profile
    key = "e" if metric == "image" else "p"
    ref = measure(sum(top.values()) / len(top))
    last = med[ladder[-1]]
    # Each contestant's pooled pair errs by 1/sqrt 2 of one render; the mean of K of them by
    # the root sum square over K.
    ref_noise = float(np.sqrt(sum((last[f"{key} {who}"] / np.sqrt(2)) ** 2 for who in top)) / len(top))
    lines = [
        f"Cells solver (`tprf render --method cells --cell-size C --eye-grid G`, whole process), error "
        f"= relative L1 of the {'result' if metric == 'image' else 'image-summed profile'} against the "
        f"path contestants' top-rung renders pooled ({len(top)} pairs at {ladder[-1]} spp; that "
        f"reference's own noise about {100 * ref_noise:.3f}%, so a smaller error cannot be told apart "
        "from it):",
        "",
        "| cell size m | eye grid | s | error | first bin with energy | reference's first |",
        "| ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    curve = []
    for cell_size, eye_grid in settings:
        times, img = [], None
        for _ in range(reps):
            t, img = run_cells(scene, cell_size, eye_grid, os.path.join(tmp, "cells.npy"))
            times.append(t)
        t = statistics.median(times)
        got = measure(img)
        err = float(np.abs(got - ref).sum() / np.abs(ref).sum())
        first = lambda x: int(np.argmax(profile(x) > 0)) if profile(x).any() else -1
        curve.append((t, err))
        lines.append(f"| {cell_size} | {eye_grid} | {t:.3f} | {100 * err:.3f}% | {first(img)} | {first(ref)} |")
        print(f"[{name}] cells {cell_size}/{eye_grid} done", flush=True)
    mt_curve = [(med[s]["mt"], med[s][f"{key} mt"]) for s in ladder]
    lines += [
        "",
        "| target error | mitransient warm s | cells s (cheapest setting reaching it) | mitransient warm / cells | mitransient whole / cells |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for target in targets:
        b, xb = time_at(mt_curve, target)
        reached = [t for t, e in curve if e <= target]
        mark = " (extrapolated)" if xb else ""
        if reached and target > ref_noise:
            a = min(reached)
            lines.append(f"| {100 * target:g}% | {b:.3f}{mark} | {a:.3f} | {b / a:.1f}x | {(b + startup) / a:.1f}x |")
        else:
            why = "below the reference's noise" if target <= ref_noise else "not reached on this ladder"
            lines.append(f"| {100 * target:g}% | {b:.3f}{mark} | {why} | | |")
    return "\n".join(lines)


def pair_error(a, b):
    """The error of one render from two independent ones (see the module's step 2)."""
    return float(np.abs(a - b).sum() / np.abs(0.5 * (a + b)).sum() / np.sqrt(2))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="short ladders (a check that it runs)")
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--scenes", default="corner,cornell")
    p.add_argument("--samplers", default="sobol,independent", help="tprf's samplers to race (render --sampler)")
    p.add_argument("--cells", action="store_true", help="race the cells solver too (its ladder in CELLS)")
    p.add_argument("--out", default=os.path.join(ROOT, "benches", "race", "results.md"))
    a = p.parse_args()
    check_tools()
    import tempfile

    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        parts = [race(n, a.quick, a.reps, a.samplers.split(","), tmp, a.cells) for n in a.scenes.split(",")]
    header = (
        f"Race run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores, "
        f"load {load:.1f} at the start, {a.reps} repeats (medians){', quick' if a.quick else ''}: "
        f"`python3 benches/race/race.py{' --quick' if a.quick else ''}{' --cells' if a.cells else ''} "
        f"--reps {a.reps} --samplers {a.samplers}`"
    )
    text = header + "\n\n" + "\n\n".join(parts) + "\n"
    with open(a.out, "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
