"""The general projective camera: any rank-3 3x4 matrix ``P``, finite or at infinity."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks, geometry
from .base import Camera
from .pinhole import Pinhole


class ProjectiveCamera(Camera):
    """General projective camera: any rank-3 3x4 matrix ``P = [M | p4]``, ``x = P X``.

    * finite (det M != 0): decomposed as ``P ~ K [R | t]`` (``geometry.decompose``) and rendered
      exactly like that :class:`Pinhole`; depth is H&Z's ``sign(det M) w / (T ||m^3||)``.
    * at infinity (det M = 0, affine or not): ``(u, v) = (x/w, y/w)``, imaged iff ``w != 0``;
      the viewing rays are parallel to ``d`` (``M d = 0``, ``geometry.viewing_direction``) and
      depth is the signed distance ``d . X`` from the plane through the world origin
      orthogonal to d.
    """

    def __init__(self, P: Any) -> None:
        self.P = geometry.as_projection_matrix(P)
        self.P.setflags(write=False)
        self.classification = geometry.classify(self.P)
        if self.classification == "finite":
            self._pinhole = Pinhole.from_matrix(self.P)
            self._d = None
        else:
            self._pinhole = None
            self._d = geometry.viewing_direction(self.P)
        self._freeze()

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["ProjectiveCamera"]:
        """A finite camera (a scaled pinhole matrix, either sign) and one at infinity (an affine
        camera under a homography with a perspective row)."""
        from .affine import AffineCamera

        pin = Pinhole.examples(rng, width, height)[0]
        dist = float(pin.t[2])
        A = AffineCamera.from_pinhole(pin, dist).matrix()
        h = rng.uniform(0.02, 0.3) * rng.choice([-1.0, 1.0]), rng.uniform(-0.3, 0.3)
        H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [h[0] / max(width, height), h[1] / max(width, height), 1.0]])
        lam = rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 20.0, 2)
        return [cls(lam[0] * pin.matrix()), cls(lam[1] * H @ A)]

    @property
    def kind(self) -> str:  # type: ignore[override]
        return "pinhole" if self._pinhole is not None else "projective_at_infinity"

    @property
    def depth_domain(self) -> tuple[float, float]:  # type: ignore[override]
        return (0.0, float("inf")) if self._pinhole is not None else (-float("inf"), float("inf"))

    @property
    def is_finite(self) -> bool:
        return self._pinhole is not None

    @property
    def pinhole(self) -> Pinhole:
        """The equivalent :class:`Pinhole` of a finite camera."""
        if self._pinhole is None:
            raise ValueError("a camera at infinity has no pinhole decomposition")
        return self._pinhole

    def matrix(self) -> np.ndarray:
        return self.P.copy()

    def _fields(self) -> dict[str, Any]:
        return {"P": self.P}

    @property
    def center(self) -> np.ndarray:
        """Homogeneous centre (4,), see ``geometry.camera_center``."""
        return geometry.camera_center(self.P)

    def linear_stage(self) -> np.ndarray:
        """Finite: ``[R | t]`` of the decomposition. At infinity: the rows of P and the depth
        row ``(d, 0)``."""
        if self._pinhole is not None:
            return self._pinhole.linear_stage()
        return np.vstack([self.P, np.append(self._d, 0.0)])

    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._pinhole is not None:
            return self._pinhole.img_from_cam(cam)
        x, y, w, d = cam[:, 0], cam[:, 1], cam[:, 2], cam[:, 3]
        with np.errstate(all="ignore"):
            uv = np.column_stack([x / w, y / w])
        uv[w == 0] = np.nan
        return uv, d.copy()

    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        if self._pinhole is not None:
            return self._pinhole.back_project(uv, depth)
        o, d = self.rays(uv)
        return o + _checks.depth_values(depth, len(o))[:, None] * d

    def raster_stage(self) -> tuple[np.ndarray, bool, np.ndarray]:
        """Finite: the pinhole's. At infinity: ``[P; (d, 0)]``, parallel along d."""
        if self._pinhole is not None:
            return self._pinhole.raster_stage()
        return self.linear_stage(), False, self._d.copy()

    def ray_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """Finite cameras: the pinhole's. Cameras at infinity have rational rays (see rays)."""
        return self.pinhole.ray_stage()

    def ray_inverse(self) -> np.ndarray:
        """At infinity: ``Q^-1`` of ``Q = [P; (d, 0)]`` (4, 4), which maps (X, 1) to
        (x, y, w, depth); the ray of (u, v) is ``Q^-1 (lam u, lam v, lam, s)`` with lam fixed by
        the last coordinate being 1."""
        return np.linalg.inv(self.linear_stage())

    def rays(self, uv: Any) -> tuple[np.ndarray, np.ndarray]:
        if self._pinhole is not None:
            return self._pinhole.rays(uv)
        uv = self._image_coords(uv)
        q = self.ray_inverse()
        u, v = uv[:, 0], uv[:, 1]
        with np.errstate(all="ignore"):
            lam = 1.0 / ((q[3, 0] * u + q[3, 1] * v) + q[3, 2])   # at depth 0
            dlam = -q[3, 3] * lam                                 # change per unit depth
            origin = np.column_stack([((q[k, 0] * (lam * u) + q[k, 1] * (lam * v)) + q[k, 2] * lam)
                                      for k in range(3)])
            direction = np.column_stack([((q[k, 0] * (dlam * u) + q[k, 1] * (dlam * v))
                                          + q[k, 2] * dlam) + q[k, 3] for k in range(3)])
        bad = ~np.isfinite(lam)
        origin[bad] = np.nan
        direction[bad] = np.nan
        return origin, direction

    def _repr_fields(self) -> str:
        return f"{self.classification}"
