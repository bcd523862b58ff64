#!/usr/bin/env python3
"""How the cells solver's direct light converges on scenes/tmf8820-plane.json, grid by grid, plain
and extrapolated (the figures of BENCHMARKS.md's "Extrapolated direct light").

  python3 tools/cells_direct_levels.py TPRF

`--tol 0` keeps every pixel refining to the cap, 8 times `--eye-grid`, so `--eye-grid G` for
G = 1, 2, ..., 64 gives the fixed grids 8, 16, ..., 512 per zone edge. Each grid's error is its
relative L1 distance (the eye's bins, per zone) from the extrapolation of the two finest,
(4 H_512 - H_256) / 3; the extrapolation of grid n is (4 H_n - H_{n/2}) / 3.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    binary = sys.argv[1]
    scene = os.path.join(REPO, "scenes", "tmf8820-plane.json")
    grids = {}
    with tempfile.TemporaryDirectory() as folder:
        for g in [1, 2, 4, 8, 16, 32, 64]:
            out = os.path.join(folder, f"g{g}.npy")
            subprocess.run(
                [binary, "render", scene, "--method", "cells", "--tol", "0", "--eye-grid", str(g), "-o", out],
                check=True,
                capture_output=True,
            )
            data = np.load(out)
            grids[8 * g] = data.reshape(-1, data.shape[-1])
    extrapolated = {n: (4 * grids[n] - grids[n // 2]) / 3 for n in grids if n // 2 in grids}
    reference = extrapolated[512]

    def error(h):
        return np.abs(h - reference).sum(axis=1) / reference.sum(axis=1)

    print("| grid | plain: error per zone | extrapolated: error per zone |")
    print("|---|---|---|")
    for n in sorted(grids):
        if n == 512:
            continue
        plain = " ".join(f"{e:.1e}" for e in error(grids[n]))
        extra = " ".join(f"{e:.1e}" for e in error(extrapolated[n])) if n in extrapolated else "-"
        print(f"| {n} | {plain} | {extra} |")


if __name__ == "__main__":
    main()
