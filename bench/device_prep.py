"""Before a GPU visit: compile camkernels' Warp modules for Hopper (sm_90, CUBIN) into
.device/warpcache so the lent machine finds them in its kernel cache instead of compiling (device
time is scarce); the CPU modules too, so the cpu/cuda agreement tests start at once.
Run from the repository root after the last kernel change: python bench/device_prep.py

Every module of the package ``camkernels.kernels`` is imported and every Warp module holding
camkernels kernels is compiled, whatever file the kernels live in."""

import importlib
import os
import pkgutil
import sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.environ["WARP_CACHE_PATH"] = os.path.join(root, ".device", "warpcache")

import warp as wp  # noqa: E402

wp.config.log_level = wp.LOG_WARNING
wp.init()

import camkernels.kernels as ckk  # noqa: E402

for info in pkgutil.walk_packages(ckk.__path__, ckk.__name__ + "."):
    importlib.import_module(info.name)
try:  # where Warp keeps its registry of modules (moved into warp._src in 1.20)
    from warp._src.context import user_modules
except ImportError:
    from warp.context import user_modules

mods = [m for name, m in sorted(user_modules.items()) if name.startswith("camkernels.") and m.kernels]
for mod in mods:
    print(mod.name)
    for path in wp.compile_aot_module(mod, arch=90, use_ptx=False):
        print("  ", path)
    wp.load_module(mod, device="cpu")  # x86-64 there as here
sys.exit(0)
