"""One mitransient render of a tprf race scene, as its own process.

Usage: python3 benches/race/mt_render.py SCENE SPP SEED OUT.npy
SCENE is `corner` (scenes/corner.json) or `cornell` (scenes/cornell-box.json), set up in
mitransient's terms as docs/peer-renderer.md says (mono albedos, one-sided diffuse, box filter,
near_clip 1e-6, start_opl/bin_width_opl as tprf's bins). A first render of one sample compiles the
kernels; the timed render follows, in renders of at most 65 536 samples each (mitransient
accumulates in float32, which biases longer renders), averaged. Prints `warm_s SECONDS` (the
timed renders only) and writes the transient image as (height, width, bins) float64."""
import sys
import time

import numpy as np

# mitransient's float32 film is biased beyond about 2^16 samples in one render.
MAX_SPP_PER_RENDER = 65536


def corner_scene(mi):
    """scenes/corner.json: floor z = 0 and wall x = 1, albedo 0.8, a 1 J/sr point light at the
    eye, a one-pixel 90 degree pinhole looking at (1, 0, 0), bins of 1 cm from 0 m, 600 of them."""
    white = {"type": "diffuse", "reflectance": {"type": "uniform", "value": 0.8}}
    T = mi.ScalarTransform4f
    return {
        "type": "scene",
        "integrator": {"type": "transient_path", "max_depth": -1},
        "floor": {"type": "rectangle", "bsdf": white},  # [-1, 1]^2 at z = 0, normal +z
        "wall": {
            "type": "rectangle",
            "bsdf": white,
            # local z (the normal) to -x, local x to +z; centred at (1, 0, 1): y, z in [-1, 1], [0, 2]
            "to_world": T().translate([1.0, 0.0, 1.0]) @ T().rotate([0, 1, 0], -90),
        },
        "light": {"type": "point", "position": [0.5, 0.0, 0.5], "intensity": {"type": "uniform", "value": 1.0}},
        "sensor": {
            "type": "perspective",
            "fov": 90,
            "fov_axis": "x",
            "near_clip": 1e-6,
            "to_world": T().look_at(origin=[0.5, 0.0, 0.5], target=[1.0, 0.0, 0.0], up=[0, 0, 1]),
            "film": {
                "type": "transient_hdr_film",
                "width": 1,
                "height": 1,
                "temporal_bins": 600,
                "start_opl": 0.0,
                "bin_width_opl": 0.01,
                "rfilter": {"type": "box"},
            },
        },
    }


def cornell_scene(mi):
    """scenes/cornell-box.json: Mitsuba's Cornell box with tprf's mono albedos and light, 32 x 32
    pixels, 300 bins of 1 cm from 3.8 m (tools/mitransient_cornell.py)."""
    d = mi.cornell_box()
    d["white"]["reflectance"] = {"type": "uniform", "value": 0.7363}
    d["red"]["reflectance"] = {"type": "uniform", "value": 0.1552}
    d["green"]["reflectance"] = {"type": "uniform", "value": 0.2983}
    d["light"]["emitter"]["radiance"] = {"type": "uniform", "value": 14.40}
    d["integrator"] = {"type": "transient_path", "max_depth": -1}
    d["sensor"]["near_clip"] = 1e-6
    d["sensor"]["film"] = {
        "type": "transient_hdr_film",
        "width": 32,
        "height": 32,
        "temporal_bins": 300,
        "start_opl": 3.8,
        "bin_width_opl": 0.01,
        "rfilter": {"type": "box"},
    }
    return d


def main(scene_name, spp, seed, out):
    import mitsuba as mi

    mi.set_variant("llvm_ad_mono")
    import mitransient  # noqa: F401  (registers the transient plugins)

    build = {"corner": corner_scene, "cornell": cornell_scene}[scene_name]
    scene = mi.load_dict(build(mi))
    mi.render(scene, spp=1, seed=seed + 1_000_000)  # compiles the kernels
    total = None
    renders = 0
    left = spp
    started = time.perf_counter()
    while left > 0:
        n = min(left, MAX_SPP_PER_RENDER)
        _, transient = mi.render(scene, spp=n, seed=seed * 4096 + renders)
        image = np.array(transient, dtype=np.float64)
        if image.ndim == 4:
            image = image[..., 0]
        # Each render is a mean over its own samples: weight by their number.
        total = image * n if total is None else total + image * n
        renders += 1
        left -= n
    warm = time.perf_counter() - started
    np.save(out, total / spp)
    print(f"warm_s {warm:.6f}")


if __name__ == "__main__":
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4])
