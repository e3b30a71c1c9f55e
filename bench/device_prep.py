"""Before a GPU visit: compile the Warp modules for Hopper (sm_90, CUBIN) into .device/warpcache so
the lent machine finds them in its kernel cache instead of compiling (device time is scarce); the
CPU modules too.
Run from the repository root after the last kernel change: python bench/device_prep.py
(add --tuning for the ray caster variants of bench/tuning.py and bench/points_probe.py)"""

import os
import sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.environ["WARP_CACHE_PATH"] = os.path.join(root, ".device", "warpcache")

import warp as wp  # noqa: E402

wp.config.log_level = wp.LOG_WARNING
wp.init()

import camkernels.kernels.keys as kk  # noqa: E402
import camkernels.kernels.mesh as km  # noqa: E402
import camkernels.kernels.points as kp  # noqa: E402

for mod in (kp, km, kk):
    for path in wp.compile_aot_module(mod, arch=90, use_ptx=False):
        print(path)
    # and for the CPU (x86-64 there as here), so the cpu/cuda agreement tests start at once
    wp.load_module(mod, device="cpu")
for mod in (km.RAYCAST["stage"].module, km.curvecast.module):  # (RAYCAST_FILTERED: the same module)  # the casters' own modules
    for path in wp.compile_aot_module(mod, arch=90, use_ptx=False):
        print(path)
    wp.load_module(mod, device="cpu")
if "--tuning" in sys.argv:  # the ray caster variants of bench/tuning.py, one module each
    sys.path.insert(0, os.path.join(root, "bench"))
    import tuning  # noqa: E402

    import points_probe  # noqa: E402

    kernels = list(tuning.raycast_variants().values()) + list(tuning.filtered_variants().values())
    kernels += list(tuning.resolve_parts().values()) + list(tuning.first_launch_parts().values())
    kernels += list(tuning.curvecast_variants().values())
    for mod in [k.module for k in kernels] + [points_probe]:
        for path in wp.compile_aot_module(mod, arch=90, use_ptx=False):
            print(path)
sys.exit(0)
