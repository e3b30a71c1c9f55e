"""The pinhole camera ``K [R | t]``."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks, geometry
from .base import Camera, random_view


def _intrinsics(K: Any) -> np.ndarray:
    K = _checks.float_matrix(K, "K", (3, 3))
    if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0:
        raise ValueError(f"K must be upper triangular, got {K.tolist()}")
    if not (K[0, 0] > 0 and K[1, 1] > 0 and K[2, 2] > 0):
        raise ValueError(f"K must have a positive diagonal (fx, fy > 0), got {np.diag(K).tolist()}")
    K = K / K[2, 2]
    K.setflags(write=False)
    return K


class Pinhole(Camera):
    """Pinhole (central projection) camera ``P = K R [I | -C] = K [R | t]``, ``t = -R C``.

        K = [[fx, s, cx],
             [0, fy, cy],
             [0,  0,  1]]

    World to camera: ``X_cam = R X + t`` (x right, y down, z forward); image:
    ``u = fx x/z + s y/z + cx``, ``v = fy y/z + cy``; depth = ``z`` (the camera z coordinate),
    imaged iff ``z > 0``. Pixel centres sit at half-integers (see ``conventions``): use
    ``conventions.K_from_opencv`` for OpenCV/COLMAP intrinsics.

    Args:
        K: (3, 3) upper-triangular intrinsics with positive diagonal (normalised to K[2,2] = 1).
        R: (3, 3) rotation, world to camera (default identity).
        t: (3,) translation (default zeros); give either ``t`` or ``C``.
        C: (3,) camera centre in world coordinates.
    """

    kind = "pinhole"

    def __init__(self, K: Any, R: Any = None, t: Any = None, *, C: Any = None) -> None:
        self.K = _intrinsics(K)
        self.R = _checks.rotation(np.eye(3) if R is None else R, "R")
        if t is not None and C is not None:
            raise ValueError("give either t or C, not both")
        if C is not None:
            C = _checks.float_matrix(C, "C", (3,))
            t = -self.R @ C
        self.t = _checks.float_matrix(np.zeros(3) if t is None else t, "t", (3,))
        self._freeze()

    @classmethod
    def from_intrinsics(cls, *, f: float | None = None, fx: float | None = None,
                        fy: float | None = None, cx: float = 0.0, cy: float = 0.0,
                        skew: float = 0.0, R: Any = None, t: Any = None,
                        C: Any = None) -> "Pinhole":
        """Build from focal length(s) in pixels (``f`` for square pixels, or ``fx`` and ``fy``),
        principal point ``(cx, cy)`` in pixels, skew ``s``, and a pose (R, t) or (R, C)."""
        if f is not None and (fx is not None or fy is not None):
            raise ValueError("give either f or fx/fy, not both")
        if f is not None:
            fx = fy = _checks.real_scalar(f, "f", positive=True)
        if fx is None or fy is None:
            raise ValueError("give the focal length: f, or both fx and fy")
        fx = _checks.real_scalar(fx, "fx", positive=True)
        fy = _checks.real_scalar(fy, "fy", positive=True)
        K = np.array([[fx, _checks.real_scalar(skew, "skew"), _checks.real_scalar(cx, "cx")],
                      [0.0, fy, _checks.real_scalar(cy, "cy")],
                      [0.0, 0.0, 1.0]])
        return cls(K, R, t, C=C)

    @classmethod
    def from_matrix(cls, P: Any) -> "Pinhole":
        """Build from a finite 3x4 camera matrix by RQ decomposition (``geometry.decompose``)."""
        K, R, t = geometry.decompose(P)
        return cls(K, R, t)

    @classmethod
    def from_fov(cls, width: Any, height: Any, fov_x: Any = None, fov_y: Any = None, *,
                 degrees: bool = True, R: Any = None, t: Any = None, C: Any = None) -> "Pinhole":
        """A camera whose image of ``width`` x ``height`` pixels spans the full field of view
        ``fov_x`` across and / or ``fov_y`` down (degrees, or radians with ``degrees=False``;
        one of them alone: square pixels), principal point at the image centre (W/2, H/2), at pose
        (R, t) or (R, C). A point on the axis images at the centre, one ``fov_x / 2`` off it at
        the left or right border (u = 0 or W)."""
        w = _checks.real_scalar(width, "width", positive=True)
        h = _checks.real_scalar(height, "height", positive=True)
        deg = _checks.flag(degrees, "degrees")

        def focal(fov: Any, name: str, half: float) -> float | None:
            if fov is None:
                return None
            a = _checks.real_scalar(fov, name)
            a = np.radians(a) if deg else a
            if not 0.0 < a < np.pi:
                raise ValueError(f"{name} must lie in (0, {'180' if deg else 'pi'}), got {fov}")
            return half / np.tan(0.5 * a)

        fx, fy = focal(fov_x, "fov_x", 0.5 * w), focal(fov_y, "fov_y", 0.5 * h)
        if fx is None and fy is None:
            raise ValueError("give fov_x, fov_y or both")
        fx = fy if fx is None else fx
        fy = fx if fy is None else fy
        return cls.from_intrinsics(fx=fx, fy=fy, cx=0.5 * w, cy=0.5 * h, R=R, t=t, C=C)

    @classmethod
    def from_opengl(cls, projection: Any, view: Any, width: Any, height: Any) -> "Pinhole":
        """The camera of an OpenGL (Blender, three.js) perspective ``projection`` (4x4, e.g.
        ``glFrustum`` / ``gluPerspective``: last row (0, 0, -1, 0)) and ``view`` matrix (4x4 world
        to eye: the camera looks down its -z with y up) over a ``width`` x ``height`` viewport.

        Eye (xe, ye, ze) is our camera (x, y, z) = (xe, -ye, -ze); the NDC square [-1, 1]^2 spans
        the image (window y up, image rows down), so with P = projection:
        ``fx = W P00 / 2, skew = -W P01 / 2, cx = W (1 - P02) / 2, fy = H P11 / 2,
        cy = H (1 + P12) / 2``. Both put pixel centres at half-integers. A view rotation off by
        up to 1e-6 (float32 matrices) is orthonormalised. ValueError for a non-perspective
        projection (an orthographic one: use ``ScaledOrthographic``)."""
        P = _checks.float_matrix(projection, "projection", (4, 4))
        V = _checks.float_matrix(view, "view", (4, 4))
        w = _checks.real_scalar(width, "width", positive=True)
        h = _checks.real_scalar(height, "height", positive=True)
        if P[3, 0] != 0 or P[3, 1] != 0 or P[3, 3] != 0 or not P[3, 2] < 0:
            raise ValueError(f"projection must be perspective with last row (0, 0, -w, 0), w > 0, got {P[3].tolist()}")
        P = P / -P[3, 2]
        if P[1, 0] != 0 or P[0, 3] != 0 or P[1, 3] != 0:
            raise ValueError("projection must map the eye's origin to the centre of projection "
                             f"(P[0, 3] = P[1, 3] = P[1, 0] = 0), got rows {P[:2].tolist()}")
        if np.abs(V[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-9:
            raise ValueError(f"view must be a rigid motion with last row (0, 0, 0, 1), got {V[3].tolist()}")
        flip = np.array([1.0, -1.0, -1.0])
        R = flip[:, None] * V[:3, :3]
        err = np.abs(R @ R.T - np.eye(3)).max()
        if 1e-9 < err <= 1e-6 and np.linalg.det(R) > 0:
            U, _, Wt = np.linalg.svd(R)
            R = U @ Wt
        K = np.array([[0.5 * w * P[0, 0], -0.5 * w * P[0, 1], 0.5 * w * (1.0 - P[0, 2])],
                      [0.0, 0.5 * h * P[1, 1], 0.5 * h * (1.0 + P[1, 2])],
                      [0.0, 0.0, 1.0]])
        return cls(K, R, flip * V[:3, 3])

    def _fields(self) -> dict[str, Any]:
        return {"K": self.K, "R": self.R, "t": self.t}

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["Pinhole"]:
        v = random_view(rng, width, height)
        return [cls.from_intrinsics(fx=v["fx"], fy=v["fy"], cx=v["cx"], cy=v["cy"], skew=v["skew"],
                                    R=v["R"], t=v["t"])]

    # parameters ----------------------------------------------------------------------
    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def skew(self) -> float:
        return float(self.K[0, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def center(self) -> np.ndarray:
        """Camera centre ``C = -R^T t`` in world coordinates, (3,)."""
        return -self.R.T @ self.t

    def matrix(self) -> np.ndarray:
        """The 3x4 camera matrix ``K [R | t]``."""
        return self.K @ np.column_stack([self.R, self.t])

    # stages --------------------------------------------------------------------------
    def linear_stage(self) -> np.ndarray:
        """``[R | t]``: camera coordinates (x, y, z)."""
        return np.column_stack([self.R, self.t])

    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = cam[:, 0], cam[:, 1], cam[:, 2]
        with np.errstate(all="ignore"):
            iz = 1.0 / z
            xn, yn = x * iz, y * iz
            u = self.fx * xn + self.skew * yn + self.cx
            v = self.fy * yn + self.cy
        uv = np.column_stack([u, v])
        uv[~(z > 0)] = np.nan
        return uv, z.copy()

    def cam_from_img(self, uv: Any, depth: Any) -> np.ndarray:
        """Camera coordinates of the point seen at ``uv`` (N, 2) with depth z: (N, 3)."""
        uv = self._image_coords(uv)
        z = _checks.depth_values(depth, len(uv))
        yn = (uv[:, 1] - self.cy) / self.fy
        xn = (uv[:, 0] - self.cx - self.skew * yn) / self.fx
        return np.column_stack([xn * z, yn * z, z])

    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        cam = self.cam_from_img(uv, depth)
        return (cam - self.t) @ self.R

    def raster_stage(self) -> tuple[np.ndarray, bool, np.ndarray]:
        """``[K [R | t]; r3 t3]``, central, anchored at C."""
        Rt = np.column_stack([self.R, self.t])
        return np.vstack([self.K @ Rt, Rt[2]]), True, self.center

    def ray_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """Origin: the centre C; direction: ``R^T K^-1 (u, v, 1)`` (camera z = 1)."""
        Ao = np.zeros((3, 3))
        Ao[:, 2] = self.center
        Kinv = np.linalg.inv(self.K)
        Kinv[2] = (0.0, 0.0, 1.0)
        return Ao, self.R.T @ Kinv

    def _repr_fields(self) -> str:
        return f"fx={self.fx:g}, fy={self.fy:g}, cx={self.cx:g}, cy={self.cy:g}, skew={self.skew:g}"
