"""mitransient's render of the Cornell box as tprf's scenes/cornell-box.json sets it up.

Usage: python3 tools/mitransient_cornell.py SAMPLES_PER_PIXEL [OUT.npy]  (default OUT: mt.npy)
Needs `pip install mitsuba mitransient` and, on a CPU, `apt-get install libllvm19`
(docs/peer-renderer.md). Writes the transient image as (height, width, bins) float32. The scene
is the race's (benches/race/mt_render.py); this is one render of it in one call, as the
README's comparison made it."""
import os
import sys
import time

import mitsuba as mi
import numpy as np

mi.set_variant('llvm_ad_mono')
import mitransient  # noqa: E402,F401  (registers the transient plugins)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'benches', 'race'))
from mt_render import cornell_scene  # noqa: E402

scene = mi.load_dict(cornell_scene(mi))
spp = int(sys.argv[1])
t = time.time()
steady, transient = mi.render(scene, spp=spp)
tr = np.array(transient)
print('time', time.time() - t, tr.shape)
np.save(sys.argv[2] if len(sys.argv) > 2 else 'mt.npy', tr[..., 0] if tr.ndim == 4 else tr)
