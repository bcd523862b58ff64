"""mitransient's render of the Cornell box as tprf's scenes/cornell-box.json sets it up.

Usage: python3 tools/mitransient_cornell.py SAMPLES_PER_PIXEL [OUT.npy]  (default OUT: mt.npy)
Needs `pip install mitsuba mitransient` and, on a CPU, `apt-get install libllvm19`
(docs/peer-renderer.md). Writes the transient image as (height, width, bins) float32."""
import mitsuba as mi, numpy as np, sys, time
mi.set_variant('llvm_ad_mono')
import mitransient as mitr
d = mi.cornell_box()
d['white']['reflectance'] = {'type': 'uniform', 'value': 0.7363}
d['red']['reflectance'] = {'type': 'uniform', 'value': 0.1552}
d['green']['reflectance'] = {'type': 'uniform', 'value': 0.2983}
d['light']['emitter']['radiance'] = {'type': 'uniform', 'value': 14.40}
d['integrator'] = {'type': 'transient_path', 'max_depth': -1}
d['sensor']['near_clip'] = 1e-6
d['sensor']['film'] = {'type': 'transient_hdr_film', 'width': 32, 'height': 32, 'temporal_bins': 300,
    'start_opl': 3.8, 'bin_width_opl': 0.01, 'rfilter': {'type': 'box'}}
scene = mi.load_dict(d)
spp = int(sys.argv[1])
t=time.time()
steady, transient = mi.render(scene, spp=spp)
tr = np.array(transient)
print('time', time.time()-t, tr.shape)
np.save(sys.argv[2] if len(sys.argv) > 2 else 'mt.npy', tr[..., 0] if tr.ndim == 4 else tr)
