#!/usr/bin/env python3
"""Zone peaks of a `tprf render --method cells` result against path renders of the same scene
with different seeds (issue 16 part 3: "zone peaks within 0.01 bins of a converged path render").

  python3 tools/cells_peaks.py CELLS.npy PATH_SEED1.npy PATH_SEED2.npy [...]

Each zone's peak is its largest bin refined by the parabola through it and its two neighbours
(sub-bin position, in bins from the window start). The path renders' spread between seeds gives
their own peak error: the standard deviation of one seed, and of the mean of all (sd / sqrt(n));
the cells peak's difference from the path mean is printed with its z score against the latter.
A path mean is converged enough for a 0.01-bin check only where its standard error is well
below 0.01 bins.
"""
import argparse
import math
import statistics

import numpy as np


def peak(histogram):
    """The sub-bin position of the largest bin of `histogram`, by the parabola through it and its
    neighbours (the bin itself at either end of the window)."""
    i = int(np.argmax(histogram))
    if i == 0 or i + 1 == len(histogram):
        return float(i)
    a, b, c = histogram[i - 1], histogram[i], histogram[i + 1]
    curvature = a - 2.0 * b + c
    return i + (0.5 * (a - c) / curvature if curvature < 0.0 else 0.0)


def zones(path):
    data = np.load(path)
    return data.reshape(-1, data.shape[-1])


def main():
    p = argparse.ArgumentParser()
    p.add_argument("cells")
    p.add_argument("paths", nargs="+")
    a = p.parse_args()
    if len(a.paths) < 2:
        raise SystemExit("give at least two path renders (their spread is the path's error)")
    cells = zones(a.cells)
    paths = [zones(x) for x in a.paths]
    print("| zone | cells peak (bins) | path mean | path sd per seed | path mean's se | cells - path | z |")
    print("|---|---|---|---|---|---|---|")
    for z in range(cells.shape[0]):
        c = peak(cells[z])
        seeds = [peak(h[z]) for h in paths]
        mean = statistics.mean(seeds)
        sd = statistics.stdev(seeds)
        se = sd / math.sqrt(len(seeds))
        zscore = (c - mean) / se if se > 0 else float("inf")
        print(f"| {z} | {c:.4f} | {mean:.4f} | {sd:.4f} | {se:.4f} | {c - mean:+.4f} | {zscore:+.1f} |")


if __name__ == "__main__":
    main()
