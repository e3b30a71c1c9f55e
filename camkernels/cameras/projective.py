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

    def rays(self, uv: Any) -> tuple[np.ndarray, np.ndarray]:
        if self._pinhole is not None:
            return self._pinhole.rays(uv)
        uv = self._image_coords(uv)
        # The ray {X : P X ~ (u, v, 1)} is parallel to d; its point at depth 0 solves
        # (P^1 - u P^3) X = 0, (P^2 - v P^3) X = 0, d . X = 0.
        P, d = self.P, self._d
        A = np.empty((len(uv), 3, 3))
        b = np.empty((len(uv), 3))
        A[:, 0] = P[0, :3] - uv[:, :1] * P[2, :3]
        A[:, 1] = P[1, :3] - uv[:, 1:2] * P[2, :3]
        A[:, 2] = d
        b[:, 0] = -(P[0, 3] - uv[:, 0] * P[2, 3])
        b[:, 1] = -(P[1, 3] - uv[:, 1] * P[2, 3])
        b[:, 2] = 0.0
        with np.errstate(all="ignore"):
            ok = np.abs(np.linalg.det(A)) > 1e-300
            origin = np.full((len(uv), 3), np.nan)
            if ok.any():
                origin[ok] = np.linalg.solve(A[ok], b[ok][..., None])[..., 0]
        return origin, np.broadcast_to(d, origin.shape).copy()

    def _repr_fields(self) -> str:
        return f"{self.classification}"
