"""The implementations under test: the numpy reference and the Warp kernels on every available
device (cpu when Warp's CPU compiler is present, cuda:0 when a GPU is). Override the device list
with CAMKERNELS_DEVICES=cpu,cuda:0."""

import functools
import os

import warp as wp

import camkernels as ck
from camkernels import reference

wp.config.log_level = wp.LOG_WARNING
wp.init()


def _devices():
    env = os.environ.get("CAMKERNELS_DEVICES")
    if env:
        return [d.strip() for d in env.split(",") if d.strip()]
    devs = ["cpu"] if wp.is_cpu_available() else []
    if wp.is_cuda_available():
        devs.append("cuda:0")
    return devs


DEVICES = _devices()

RENDER_POINTS = {"reference": reference.render_points}
RENDER_POINTS.update({f"warp-{d}": functools.partial(ck.render_points, device=d) for d in DEVICES})

RENDER_MESH = {"reference": reference.render_mesh}
for _d in DEVICES:
    RENDER_MESH[f"warp-auto-{_d}"] = functools.partial(ck.render_mesh, device=_d)
    RENDER_MESH[f"warp-raycast-{_d}"] = functools.partial(ck.render_mesh, device=_d, method="raycast")
