"""The camera protocol every model follows.

A camera maps world points to image coordinates in two stages, as in COLMAP's models:

* ``cam_from_world``: an affine map of the world point (a matrix ``A`` acting on (X, 1)), giving
  the model's camera coordinates (for pose-based models: ``R @ X + t``; for models given as a raw
  matrix: the rows of that matrix);
* ``img_from_cam``: the model's scalar formula giving pixel coordinates and depth.

The Warp kernels in ``camkernels.kernels.cameras`` mirror both stages under the same names.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import numpy as np

from .. import _checks
from ..results import Projection


def random_view(rng: np.random.Generator, width: int, height: int) -> dict[str, Any]:
    """A random pinhole view of the unit ball around the origin, for ``Camera.examples``: R, t,
    its distance ``dist``, focal lengths fx, fy, principal point cx, cy and skew, in pixels."""
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    dist = rng.uniform(2.0, 12.0)
    f = rng.uniform(0.3, 1.5) * max(width, height) * dist / 2.0
    return {"R": R, "t": np.array([*rng.uniform(-0.3, 0.3, 2), dist]), "dist": dist, "fx": f,
            "fy": f * rng.uniform(0.7, 1.4), "cx": rng.uniform(0, width), "cy": rng.uniform(0, height),
            "skew": rng.uniform(-0.1, 0.1) * f}


def apply_linear(A: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``A @ (X, 1)`` for (N, n) points and an (m, n + 1) matrix, evaluated as the kernels do:
    ``((a0 x + a1 y) + a2 z) + a3``, one IEEE operation at a time (no fused multiply-add), so the
    numpy and Warp camera coordinates agree bit for bit."""
    c = A[:, 0] * X[:, :1]
    for j in range(1, X.shape[1]):
        c = c + A[:, j] * X[:, j:j + 1]
    return c + A[:, -1]


class Camera(abc.ABC):
    """Base class of all camera models. Instances are immutable."""

    #: Name of the kernel family that renders this model (one Warp specialisation per family).
    kind: ClassVar[str]
    #: Dimension of the world points (3; 2 for the line camera).
    world_dim: ClassVar[int] = 3
    #: Dimension of the image (2; 1 for the line camera).
    image_dim: ClassVar[int] = 2
    #: Open interval of depths the model images (besides the image-plane checks).
    depth_domain: ClassVar[tuple[float, float]] = (0.0, float("inf"))

    _frozen: bool = False

    @property
    def model(self):
        """This camera's entry in the camera registry (``registry.Model``): its Warp twin and
        what the renderers need to know about it."""
        from .registry import model

        return model(self.kind)

    @property
    def straight_rays(self) -> bool:
        """True when the pixels back-project to straight lines (``rays`` exists)."""
        return self.model.pixels == "rays"

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["Camera"]:
        """A few cameras of this class that see the unit ball around the origin in a width x
        height image (random poses and intrinsics from ``rng``): the conformance tests' cameras."""
        raise NotImplementedError(f"{cls.__name__} declares no examples (see cameras/registry.py)")

    def __setattr__(self, name: str, value: Any) -> None:
        if self._frozen:
            raise AttributeError(f"{type(self).__name__} is immutable; build a new camera instead")
        object.__setattr__(self, name, value)

    def _freeze(self) -> None:
        object.__setattr__(self, "_frozen", True)

    def _memo(self, key: Any, make: Any) -> Any:
        """A value derived from this immutable camera, made once under a hashable ``key`` (the
        kernels' parameters, per-device parameter arrays, the ray caster's last depth span)."""
        cache = self.__dict__.get("_memo_cache")
        if cache is None:
            cache = {}
            object.__setattr__(self, "_memo_cache", cache)
        if key not in cache:
            cache[key] = make()
        return cache[key]

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_memo_cache", None)  # derived (and holding Warp structs): rebuilt on use
        return state

    # --- the two stages -----------------------------------------------------------------
    @abc.abstractmethod
    def linear_stage(self) -> np.ndarray:
        """The matrix ``A`` of ``cam_from_world``: shape (m, world_dim + 1), float64."""

    def cam_from_world(self, points: Any) -> np.ndarray:
        """Camera coordinates ``A @ (X, 1)`` of world points: (N, world_dim) -> (N, m) float64."""
        X = _checks.points_array(points, dim=self.world_dim).astype(np.float64)
        return apply_linear(self.linear_stage(), X)

    @abc.abstractmethod
    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image coordinates and depth from camera coordinates.

        Returns ``(uv, depth)``: uv (N, 2) float64 pixels (line camera (N,)), NaN where the model
        does not image the point; depth (N,) float64 in world units.
        """

    # --- derived ------------------------------------------------------------------------
    def project(self, points: Any, *, near: float | None = None,
                far: float | None = None) -> Projection:
        """Project world points.

        Args:
            points: (N, 3) float array of world points (the line camera: (N, 2)).
            near, far: optional depth clip range, inclusive.

        Returns:
            ``Projection(uv, depth, valid)``: uv (N, 2) float64 pixels (line camera (N,)),
            depth (N,) float64, valid (N,) bool (finite, imaged by the model, inside near/far).
        """
        lo, hi = _checks.near_far(near, far)
        with np.errstate(all="ignore"):
            uv, depth = self.img_from_cam(self.cam_from_world(points))
        ok = np.isfinite(depth) & (depth >= lo) & (depth <= hi)
        ok &= np.isfinite(uv) if uv.ndim == 1 else np.all(np.isfinite(uv), axis=1)
        return Projection(uv=uv, depth=depth, valid=ok)

    @abc.abstractmethod
    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        """The world point seen at image coordinates ``uv`` with depth ``depth``.

        Args:
            uv: (N, 2) pixels (line camera: (N,)).
            depth: scalar or (N,) in world units.

        Returns:
            (N, world_dim) float64 world points; ``project`` maps them back to (uv, depth).
        """

    def ray_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """Matrices ``(Ao, Ad)``, each (world_dim, image_dim + 1), of the viewing rays of models
        whose rays are affine in the pixel: ``origin = Ao @ (uv, 1)``, ``direction = Ad @ (uv, 1)``
        (see :meth:`rays`). The Warp ray casters use the same matrices."""
        raise TypeError(f"{type(self).__name__} has no affine ray stage")

    def raster_stage(self) -> tuple[np.ndarray, bool, np.ndarray]:
        """For models that image straight lines as straight lines (the rasterizer's cameras):
        ``(H, central, anchor)`` with H (4, 4) mapping (X, 1) to (x, y, w, depth), pixels
        ``(x / w, y / w)``; ``central`` says whether rays leave one centre (``anchor`` = that
        centre) or are parallel (``anchor`` = their direction, along which depth grows)."""
        raise TypeError(f"{type(self).__name__} does not image straight lines as straight lines")

    def rays(self, uv: Any) -> tuple[np.ndarray, np.ndarray]:
        """Viewing rays of image points, parametrised by depth: ``X(s) = origin + s * direction``
        has depth ``s`` and projects to ``uv`` (models with ``straight_rays`` only).

        Args:
            uv: (N, 2) pixels (line camera: (N,)).
        Returns:
            origin (N, world_dim) float64 (the point at depth 0) and direction (N, world_dim)
            float64 (the change of the world point per unit of depth).
        """
        if not self.straight_rays:
            raise TypeError(f"{type(self).__name__} pixels back-project to curves, not rays; "
                            "use back_project(uv, depth)")
        uv = _checks.image_coords(uv, "uv", self.image_dim)
        uv = uv[:, None] if uv.ndim == 1 else uv
        Ao, Ad = self.ray_stage()
        return apply_linear(Ao, uv), apply_linear(Ad, uv)

    def _image_coords(self, uv: Any) -> np.ndarray:
        return _checks.image_coords(uv, "uv", self.image_dim)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._repr_fields()})"

    def _repr_fields(self) -> str:
        return ""
