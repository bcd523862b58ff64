"""The figures README.md quotes for tprf against mitransient on the Cornell box.

Usage: python3 tools/compare_cornell.py A.npy B.npy
Each file is a transient image of shape (height, width, bins): tprf's `render -o X.npy` or
tools/mitransient_cornell.py's output. Prints both window totals, the correlation of the two
steady images (each pixel summed over time), and the relative L1 difference of the time
profiles summed over all pixels (sum |a - b| / sum b). Needs numpy."""
import sys

import numpy as np


def main(path_a, path_b):
    a = np.load(path_a).astype(np.float64)
    b = np.load(path_b).astype(np.float64)
    if a.shape != b.shape:
        sys.exit(f"shapes differ: {path_a} {a.shape}, {path_b} {b.shape}")
    image_a, image_b = a.sum(axis=2).ravel(), b.sum(axis=2).ravel()
    profile_a, profile_b = a.sum(axis=(0, 1)), b.sum(axis=(0, 1))
    print(f"window total: {a.sum():.2f} ({path_a}) against {b.sum():.2f} ({path_b})")
    print(f"image correlation: {np.corrcoef(image_a, image_b)[0, 1]:.5f}")
    l1 = np.abs(profile_a - profile_b).sum() / np.abs(profile_b).sum()
    print(f"time profile (summed over pixels) relative L1: {100 * l1:.2f}%")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
