"""Host side of the curve caster (``kernels/curvecast.py``), for the camera models whose pixels
back-project to curves (``Model.pixels == "curves"``): one launch per camera. The cameras of a
batch are cast one at a time, each through the camera-frame BVH of its linear stage
(``DeviceMesh.frame_bvh``, the last ``FRAME_BVH_KEEP`` kept)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import _arrays
from .cameras.base import Camera
from .raycast import depth_span, launch_pixels, ray_tiles

if TYPE_CHECKING:
    from ._render_args import RenderArgs
    from .mesh import DeviceMesh

#: Depth pieces the curve caster splits each pixel's preimage curve into.
CURVE_PIECES = 16


def launch(mesh: DeviceMesh, cams: tuple[Camera, ...], args: RenderArgs, cull: bool, depth, face,
           bary) -> None:
    """Cast the mesh through the cameras into the flat buffers depth, face and bary (camera, row,
    column order), a camera at a time (each has its own camera-frame BVH)."""
    n = args.height * args.width
    for i, cam in enumerate(cams):
        sl = slice(i * n, (i + 1) * n)
        _launch_one(mesh, cam, args, cull, depth[sl], face[sl], bary[sl])


def _launch_one(mesh: DeviceMesh, cam: Camera, args: RenderArgs, cull: bool, depth, face, bary) -> None:
    from .kernels import curvecast as kc

    wp = _arrays.warp()
    dev = mesh.device
    Vd, extent, bvh, items = mesh.frame_bvh(cam.linear_stage())
    if len(mesh.valid_faces) == 0:
        span = np.array([[1.0, 0.0]])
        bvh_id, items = 0, wp.zeros(1, dtype=wp.int32, device=dev)
    else:
        span = np.array([depth_span(cam, mesh.bounds, args.near, args.far)])
        bvh_id = bvh.id
    tiles, total = ray_tiles(1, args.width, args.height)
    launch_pixels(kc.curvecast, total,
                  [Vd, mesh.F, items, wp.uint64(bvh_id), cam.model.kernels().params(cam),
                   wp.array(span, dtype=wp.float64, device=dev), extent, CURVE_PIECES, args.width,
                   args.height, args.near, args.far, int(cull), tiles], [depth, face, bary], dev)
    # another camera's render may replace the mesh's frame BVH and free this one as soon as
    # nothing references it: wait for the caster before returning
    wp.synchronize_device(dev)
