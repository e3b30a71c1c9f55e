"""The camera registry: one entry per camera model, the one place host code learns about a model.

A *model* here is a kernel family: the cameras whose pixels one Warp twin computes (every affine
camera shares the ``affine`` family; a finite ``ProjectiveCamera`` renders as its ``pinhole``
decomposition). Host code (``camkernels.points``, ``camkernels.mesh``, the reference, the CLI)
reads a camera's entry through ``camera.model`` and never branches on model names or classes.

How to add a model (three places; nothing else changes):

1. **numpy model**, ``camkernels/cameras/<name>.py``: a ``Camera`` subclass (``base.py``) with
   ``kind = "<name>"`` and

   * ``linear_stage()``: the matrix of ``cam_from_world`` (camera coordinates, affine in X);
   * ``img_from_cam(cam)``: pixels and depth from camera coordinates, in float64, one IEEE
     operation at a time in the order the twin uses (no fused multiply-add);
   * ``back_project(uv, depth)`` and ``depth_domain`` (the open depth interval it images);
   * ``ray_stage()`` when its pixel rays are affine in the pixel (or a ``rays`` of its own with
     a twin ray family, as ``ProjectiveCamera`` at infinity), ``raster_stage()`` when it images
     straight lines as straight lines;
   * ``examples(rng, width, height)``: a few cameras of the model that see the unit ball around
     the origin, which the conformance tests (``tests/test_conformance.py``) render.

   A central camera with a lens subclasses ``lens.LensCamera`` instead: it overrides what differs
   of ``normalised`` / ``distorted`` / ``undistorted`` / ``direction`` (pose, pixels, depth kinds,
   valid domain and rays come with it) and gives ``example_lens``.

2. **Warp twin**, ``kernels/cameras/<name>.py``: ``Params`` (a ``wp.struct``), ``params(camera)``,
   the ``@wp.func``s ``cam_from_world(p, X)`` and ``img_from_cam(p, c)`` evaluating the numpy
   model's operations in the same order (so CPU, CUDA and numpy agree bit for bit), and
   ``RAYS``: the ray family the ray casters use for its pixels (``_common.STAGE`` for a
   ``ray_stage``, a ``RayFamily`` of its own, or None for pixels that back-project to curves).
   A lens twin uses ``lens.Lens`` as ``Params`` and composes ``lens.py``'s functions.

3. **one line** in ``MODELS`` below: kind, twin module, numpy classes, and the three
   declarations the host needs: ``raster`` (the rasterizer is exact: straight lines stay
   straight), ``depth_row`` (the row of ``linear_stage`` that is the depth) and ``pixels``
   (``"rays"``: pixels back-project to straight rays; ``"curves"``: to curves, cast by
   ``kernels/curvecast.py``).

The point kernels, the rasterizer and the casters are then generated for it, ``camkernels``
exports its classes, and the conformance suite tests it against the reference (projection,
back-projection, rays, points, meshes by every method that applies, bad input). Add its row to
README's model table for users (and, for a COLMAP model, its line in ``camkernels.colmap``).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType

from .affine import AffineCamera, Orthographic, ScaledOrthographic, WeakPerspective
from .base import Camera
from .division import DivisionCamera
from .equirectangular import Equirectangular
from .eucm import EUCMCamera
from .fisheye import FisheyeCamera
from .fov import FOVCamera
from .line import LineCamera
from .opencv import OpenCVCamera
from .paraperspective import ParaPerspective
from .pinhole import Pinhole
from .projective import ProjectiveCamera
from .pushbroom import LinearPushbroom


@dataclass(frozen=True)
class Model:
    """One registered camera model (kernel family)."""

    #: ``Camera.kind`` of its instances.
    kind: str
    #: Module of its Warp twin under ``camkernels.kernels.cameras``.
    twin: str
    #: The numpy classes whose instances may have this kind.
    classes: tuple[type[Camera], ...]
    #: Straight lines image to straight lines: the rasterizer is exact (``raster_stage``).
    raster: bool
    #: Row of ``linear_stage()`` that is the depth (affine in X: it bounds a box's depths).
    depth_row: int
    #: What a pixel back-projects to: "rays" (straight) or "curves".
    pixels: str

    @property
    def world_dim(self) -> int:
        """Dimension of the world points (3; 2 for the line camera)."""
        return self.classes[0].world_dim

    def kernels(self) -> ModuleType:
        """The Warp twin module (imported on first use, so that numpy-only use needs no Warp)."""
        return importlib.import_module(f"camkernels.kernels.cameras.{self.twin}")


def _table(*models: Model) -> dict[str, Model]:
    out: dict[str, Model] = {}
    for m in models:
        if m.kind in out:
            raise ValueError(f"camera model {m.kind!r} registered twice")
        if m.pixels not in ("rays", "curves"):
            raise ValueError(f"camera model {m.kind!r}: pixels must be 'rays' or 'curves', got {m.pixels!r}")
        if len({c.world_dim for c in m.classes}) != 1:
            raise ValueError(f"camera model {m.kind!r}: its classes differ in world_dim")
        out[m.kind] = m
    return out


MODELS: dict[str, Model] = _table(
    #     kind                      twin               classes                        raster depth pixels
    Model("pinhole",                "pinhole",         (Pinhole, ProjectiveCamera),   True,  2, "rays"),
    Model("projective_at_infinity", "projective",      (ProjectiveCamera,),           True,  3, "rays"),
    Model("affine",                 "affine",          (AffineCamera, Orthographic, ScaledOrthographic,
                                                        WeakPerspective),             True,  2, "rays"),
    Model("paraperspective",        "paraperspective", (ParaPerspective,),            False, 2, "curves"),
    Model("pushbroom",              "pushbroom",       (LinearPushbroom,),            False, 2, "rays"),
    Model("line",                   "line",            (LineCamera,),                 False, 1, "rays"),
    Model("opencv",                 "opencv",          (OpenCVCamera,),               False, 2, "rays"),
    Model("fisheye",                "fisheye",         (FisheyeCamera,),              False, 2, "rays"),
    Model("fov",                    "fov",             (FOVCamera,),                  False, 2, "rays"),
    Model("division",               "division",        (DivisionCamera,),             False, 2, "rays"),
    Model("eucm",                   "eucm",            (EUCMCamera,),                 False, 2, "rays"),
    Model("equirectangular",        "equirectangular", (Equirectangular,),            False, 2, "rays"),
)

#: Every registered numpy camera class, by name, in registration order.
CLASSES: dict[str, type[Camera]] = {c.__name__: c for m in MODELS.values() for c in m.classes}


def model(kind: str) -> Model:
    """The registry entry of a kind; ValueError naming the registered ones otherwise."""
    try:
        return MODELS[kind]
    except KeyError:
        raise ValueError(f"no camera model {kind!r} is registered (camkernels.cameras.registry: "
                         f"{', '.join(MODELS)})") from None
