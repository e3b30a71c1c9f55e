"""camkernels: exact, deterministic depth and index buffers of point clouds and meshes through
every classical camera model, with a numpy reference and NVIDIA Warp kernels (CPU and CUDA).

Where to read on (``help(...)``):

* ``camkernels.project_points`` / ``render_points`` / ``prepare_points`` (``camkernels.points``):
  point clouds: input kinds and sharing, batches, chunked clouds, Warp outputs, prepared clouds,
  how the kernels work, the CPU thread split.
* ``camkernels.render_mesh`` / ``prepare_mesh`` (``camkernels.mesh``): meshes by rasterizer or ray
  caster.
* ``camkernels.reference``: the numpy definition of every buffer and the pixels that rounding
  decides (``ambiguous_points`` / ``ambiguous_mesh``).
* ``camkernels.conventions``: pixels, depth, ownership, buffer layout; ``camkernels.results``: the
  result types.
* ``camkernels.cameras``: the camera models; ``camkernels.cameras.registry``: one entry per
  model and the recipe for adding one; ``camkernels.cameras.lens``: the lens layer (distortion,
  valid domain, depth kinds) of the central cameras with a lens. ``camkernels.colmap``: COLMAP's
  camera models by name (``from_colmap``). ``camkernels.geometry``: H&Z geometry of a 3x4 ``P``.
* ``camkernels.attributes``: per-pixel attributes of mesh buffers (``interpolate``, face values,
  normals); ``camkernels.io``: camera files (COLMAP, OpenCV, transforms.json, JSON);
  ``camkernels.writers``: npz, 16-bit PNG depth, colour previews, contact sheets;
  ``camkernels.views``: camera sets (orbit, Fibonacci sphere, random, look-at) for datasets.
* ``camkernels.Scene`` (``camkernels.scene``): several objects with poses and ids, rendered with
  an instance buffer, and BOP-style per-object masks and statistics.
* ``camkernels.scenes``: the built-in default scene of ``python -m camkernels``, the tests and
  the benchmarks.

Layout: ``camkernels/`` holds the host code (models in ``camkernels/cameras/``, the reference in
``camkernels/reference/``); ``kernels/``, installed as ``camkernels.kernels``, the Warp kernels,
its file names mirroring ``camkernels/`` (``kernels/cameras/<model>.py`` is the Warp twin of
``camkernels/cameras/<model>.py``).
"""

from . import attributes, bop, colmap, conventions, geometry, reference, scenes, views, writers
from . import cameras
from .cameras import *  # noqa: F401,F403  every registered camera class
from .cameras import Camera
from .attributes import interpolate
from .colmap import from_colmap
from . import io
from .mesh import DeviceMesh, prepare_mesh, render_mesh
from .scene import ObjectInfo, Scene, SceneBuffers
from .points import DevicePoints, prepare_points, project_points, render_points
from .results import MeshBuffers, PointBuffers, Projection

__version__ = "0.1.0"

__all__ = [
    "Camera", *cameras.CLASSES,
    "from_colmap", "colmap", "io", "interpolate", "attributes", "writers", "views", "Scene", "SceneBuffers", "ObjectInfo", "bop", "project_points", "render_points", "prepare_points", "DevicePoints", "render_mesh", "prepare_mesh", "DeviceMesh", "Projection", "PointBuffers", "MeshBuffers", "geometry", "conventions", "reference", "scenes",
]
