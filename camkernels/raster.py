"""Host side of the mesh rasterizer (``kernels/raster.py``), for the camera models that image
straight lines as straight lines (``Model.raster``): per-camera parameters and the launches.

On the CPU, faces are split over threads once each share has a face per ``PIXELS_PER_SPLIT_FACE``
pixels, each share into its own key buffer (merged by elementwise min, so the buffers do not
depend on the number of threads).
"""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING

from . import _arrays, _cpu
from .cameras.base import Camera

if TYPE_CHECKING:
    from ._render_args import RenderArgs
    from .mesh import DeviceMesh

#: The CPU rasterizer splits faces over threads once each share has a face per this many pixels.
PIXELS_PER_SPLIT_FACE = 8
#: Threads of the GPU launch that strides over the tiles beyond each face's first.
EXTRA_GRID = 1 << 18


def _kernels():
    from .kernels import raster as kr

    return kr


def raster_params(camera: Camera):
    """The rasterizer's parameters of one camera (a ``kernels.raster.RasterCam``), made once."""
    return camera._memo("raster_params", lambda: _raster_params(camera))


def _raster_params(camera: Camera):
    wp = _arrays.warp()
    H, central, anchor = camera.raster_stage()
    p = _kernels().RasterCam()
    p.H = wp.mat44d(H)
    p.anchor = wp.vec3d(anchor)
    p.central = 1 if central else 0
    p.lo, p.hi = camera.depth_domain
    return p


def raster_cameras(cams: tuple[Camera, ...], device: str):
    """The rasterizer's per-camera parameters as a Warp array (kept on a single camera)."""
    wp = _arrays.warp()

    def make():
        return wp.array([raster_params(c) for c in cams], dtype=_kernels().RasterCam, device=device)

    return cams[0]._memo(("raster_array", device), make) if len(cams) == 1 else make()


def launch(mesh: DeviceMesh, cams: tuple[Camera, ...], args: RenderArgs, cull: bool, depth, face,
           bary) -> None:
    """Rasterize the mesh through the cameras into the flat buffers depth, face and bary (camera,
    row, column order): per (camera, face) its pixel box and tiles, every tile's ``atomic_min``
    of ownership keys, then the keys decoded."""
    from .kernels.keys import EMPTY_KEY

    wp = _arrays.warp()
    kr = _kernels()
    dev = mesh.device
    m, H, W = len(cams), args.height, args.width
    nf = len(mesh.faces)
    rc = raster_cameras(cams, dev)
    npix = m * H * W
    keys = wp.full(npix, EMPTY_KEY, dtype=wp.int64, device=dev)
    if nf:
        bbox = wp.empty(m * nf, dtype=wp.vec4i, device=dev)
        tiles = wp.empty(m * nf, dtype=wp.int64, device=dev)
        _cpu.run([partial(wp.launch, kr.raster_setup, dim=b - a,
                          inputs=[mesh.V, mesh.F, rc, W, H, args.near, args.far, int(cull), a,
                                  bbox, tiles], device=dev)
                  for a, b in _cpu.ranges(m * nf, dev)], [kr], dev)
        extra = wp.empty_like(tiles)
        wp.launch(kr.extra_tiles, dim=m * nf, inputs=[tiles, extra], device=dev)
        offsets = wp.empty_like(tiles)
        wp.utils.array_scan(extra, offsets, inclusive=False)
        common = [mesh.V, mesh.F, rc, W, H, args.near, args.far]
        # tile 0 of every face, then a grid of g threads strides over the other tiles, whose
        # number stays on the device (nothing waits for the host). On the CPU each thread takes a
        # share of the faces and every n-th extra tile into its own key buffer (worth it once a
        # share has a face per PIXELS_PER_SPLIT_FACE pixels), merged by min.
        n = len(_cpu.ranges(m * nf, dev, min_work=max(_cpu.MIN_WORK, npix // PIXELS_PER_SPLIT_FACE),
                            most=_cpu.most_key_buffers(npix)))
        g = EXTRA_GRID if not dev.startswith("cpu") else 1
        bufs = [keys] + [wp.full(npix, EMPTY_KEY, dtype=wp.int64, device=dev)
                         for _ in range(n - 1)]

        def share(j, faces_range, buf):
            a, b = faces_range
            wp.launch(kr.raster_first, dim=b - a, inputs=common + [tiles, bbox, a, buf], device=dev)
            wp.launch(kr.raster_extra, dim=g, inputs=common + [offsets, extra, bbox, wp.int64(j * g),
                                                              wp.int64(n * g), buf], device=dev)

        _cpu.run([partial(share, j, fr, buf) for j, (fr, buf) in
                  enumerate(zip(_cpu.split(m * nf, n), bufs))], [kr], dev)
        _cpu.merge_keys(bufs, 1, None, dev)
    _cpu.run([partial(wp.launch, kr.raster_resolve, dim=b - a,
                      inputs=[mesh.V, mesh.F, rc, W, H, a, keys, depth, face, bary], device=dev)
              for a, b in _cpu.ranges(npix, dev)], [kr], dev)
