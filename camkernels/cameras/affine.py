"""Affine cameras (cameras at infinity whose principal plane is the plane at infinity).

Every affine camera is an orthographic projection in its camera frame followed by an affine map
of the image (the seed texts' decomposition):

    P = [[K2, x0], [0, 1]] [[1,0,0,0], [0,1,0,0], [0,0,0,1]] [[R, t], [0, 1]]

with K2 = [[a11, a12], [0, a22]] upper triangular with a positive diagonal, R a rotation and x0 an
image offset. Image: ``(u, v) = K2 (x, y) + x0`` with ``(x, y, z) = R X + t``. Depth is ``z``: the
signed distance along the viewing direction ``r3 = r1 x r2`` from the plane ``z = 0``; it may be
negative, every depth is imaged. For a camera given as a raw matrix the frame is fixed by the
decomposition with ``t3 = depth_offset`` (default 0: depth measured from the plane through the
world origin orthogonal to the viewing direction).

The hierarchy (H&Z 6.3.4): orthographic (K2 = I, 5 dof), scaled orthographic (K2 = k I, 6 dof),
weak perspective (K2 = diag(ax, ay), 7 dof), affine (8 dof). Parallel world lines stay parallel.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from .. import _checks
from .base import Camera, random_view
from .pinhole import Pinhole


def _offset(principal_point: Any) -> np.ndarray:
    return _checks.float_matrix(principal_point, "principal_point", (2,))


class AffineCamera(Camera):
    """General affine camera ``P = [[m11, m12, m13, t1], [m21, m22, m23, t2], [0, 0, 0, 1]]``
    (8 dof): ``(u, v) = M2x3 X + t``.

    Args:
        P: (3, 4) matrix with last row (0, 0, 0, p34), p34 != 0 (normalised to 1) and rank-2
            left 2x3 block.
        depth_offset: depth of the world origin (default 0).
    """

    kind = "affine"
    depth_domain = (-float("inf"), float("inf"))

    def __init__(self, P: Any, *, depth_offset: float = 0.0) -> None:
        P = _checks.float_matrix(P, "P", (3, 4))
        if np.any(P[2, :3] != 0) or P[2, 3] == 0:
            raise ValueError(f"P of an affine camera must have last row (0, 0, 0, p34) with "
                             f"p34 != 0, got {P[2].tolist()}")
        P = P / P[2, 3]
        K2, R, t2 = _decompose_affine(P)
        t = np.append(t2, _checks.real_scalar(depth_offset, "depth_offset"))
        self._set(K2, R, t, np.zeros(2))

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["AffineCamera"]:
        """``from_pinhole`` of a random pinhole (skewed: a general affine camera)."""
        v = random_view(rng, width, height)
        pin = Pinhole.from_intrinsics(fx=v["fx"], fy=v["fy"], cx=v["cx"], cy=v["cy"], skew=v["skew"],
                                      R=v["R"], t=v["t"])
        return [AffineCamera.from_pinhole(pin, v["dist"])]

    def _init_pose(self, K2: np.ndarray, R: Any, t: Any, pp: Any) -> None:
        R = _checks.rotation(np.eye(3) if R is None else R, "R").copy()
        t = _checks.float_matrix(np.zeros(3) if t is None else t, "t", (3,)).copy()
        self._set(K2, R, t, _offset(pp).copy())

    def _set(self, K2: np.ndarray, R: np.ndarray, t: np.ndarray, x0: np.ndarray) -> None:
        for a in (K2, R, t, x0):
            a.setflags(write=False)
        self.K2, self.R, self.t, self.x0 = K2, R, t, x0
        self._freeze()

    @classmethod
    def _from_parts(cls, K2: np.ndarray, R: Any, t: Any, principal_point: Any) -> "AffineCamera":
        obj = cls.__new__(cls)
        obj._init_pose(np.array(K2, dtype=np.float64), R, t, principal_point)
        return obj

    @classmethod
    def from_matrix(cls, P: Any, *, depth_offset: float = 0.0, tol: float = 1e-9) -> "AffineCamera":
        """The camera of this class with matrix ``P`` (up to scale), by the decomposition
        ``M2x3 = K2 [r1; r2]`` (:meth:`decompose`). ``AffineCamera.from_matrix(P)`` is
        ``AffineCamera(P)``; on a subclass, P must belong to that class of the hierarchy within
        ``tol`` (relative to the largest entry of K2): ``Orthographic`` needs K2 = I,
        ``ScaledOrthographic`` K2 = k I, ``WeakPerspective`` K2 diagonal (ValueError naming the
        class P does belong to otherwise). The image offset goes into t (x0 = 0), t3 is
        ``depth_offset``.

        Args:
            P: (3, 4) real matrix with last row (0, 0, 0, p34), p34 != 0 (pixels per world unit
                in its first two rows).
            depth_offset: depth of the world origin, world units.
            tol: relative tolerance on K2's form.
        """
        cam = AffineCamera(P, depth_offset=depth_offset)
        if cls is AffineCamera:
            return cam
        tol = _checks.real_scalar(tol, "tol", nonnegative=True)
        got = cam.affine_class(tol)
        if _HIERARCHY.index(got) > _HIERARCHY.index(cls._affine_class):
            def a(c: str) -> str:
                return ("an " if c[0] in "ao" else "a ") + c.replace("_", " ")
            raise ValueError(f"P is {a(got)} camera (K2 = {cam.K2.tolist()}), "
                             f"not {a(cls._affine_class)} one")
        return cls._from_decomposition(cam)

    @classmethod
    def from_pinhole(cls, camera: Pinhole, zbar: float) -> "AffineCamera":
        """The zero-order (weak-perspective) approximation of a pinhole camera about depth
        ``zbar``: ``u = (fx x + s y) / zbar + cx``, ``v = fy y / zbar + cy`` (exact on the plane
        z = zbar); keeps the pinhole's frame, so depth stays the pinhole's z. This is the H&Z
        ``P_inf`` of ``geometry.affine_approximation``."""
        if not isinstance(camera, Pinhole):
            raise TypeError(f"camera must be a Pinhole, got {type(camera).__name__}")
        z = _checks.real_scalar(zbar, "zbar", positive=True)
        K2 = np.array([[camera.fx, camera.skew], [0.0, camera.fy]]) / z
        return AffineCamera._from_parts(K2, camera.R, camera.t, (camera.cx, camera.cy))

    # derived -------------------------------------------------------------------------
    def matrix(self) -> np.ndarray:
        """The 3x4 affine matrix with last row (0, 0, 0, 1)."""
        P = np.zeros((3, 4))
        P[:2, :3] = self.K2 @ self.R[:2]
        P[:2, 3] = self.K2 @ self.t[:2] + self.x0
        P[2, 3] = 1.0
        return P

    def decompose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gram-Schmidt (RQ) decomposition of the matrix: ``M2x3 = K2 [r1; r2]`` with K2 upper
        triangular with a positive diagonal and r1, r2 orthonormal, ``t2 = K2^-1 p``.

        Returns K2 (2, 2), R (3, 3) (third row ``r1 x r2``), t2 (2,)."""
        return _decompose_affine(self.matrix())

    def affine_class(self, tol: float = 1e-9) -> Literal[
            "orthographic", "scaled_orthographic", "weak_perspective", "affine"]:
        """Where the camera sits in the affine hierarchy, from its decomposition's K2."""
        K2 = self.decompose()[0]
        s = max(abs(K2).max(), 1.0)
        if abs(K2[0, 1]) > tol * s:
            return "affine"
        if abs(K2[0, 0] - K2[1, 1]) > tol * s:
            return "weak_perspective"
        if abs(K2[0, 0] - 1.0) > tol * s:
            return "scaled_orthographic"
        return "orthographic"

    def is_orthographic(self, tol: float = 1e-9) -> bool:
        """True when the rows of M2x3 are orthonormal (K2 = I)."""
        return self.affine_class(tol) == "orthographic"

    @property
    def viewing_direction(self) -> np.ndarray:
        """Unit direction of projection ``r3 = r1 x r2`` (depth increases along it), (3,)."""
        return self.R[2].copy()

    # stages --------------------------------------------------------------------------
    def linear_stage(self) -> np.ndarray:
        """``[R | t]``: camera coordinates (x, y, z)."""
        return np.column_stack([self.R, self.t])

    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = cam[:, 0], cam[:, 1], cam[:, 2]
        u = self.K2[0, 0] * x + self.K2[0, 1] * y + self.x0[0]
        v = self.K2[1, 1] * y + self.x0[1]
        return np.column_stack([u, v]), z.copy()

    def cam_from_img(self, uv: Any, depth: Any) -> np.ndarray:
        uv = self._image_coords(uv)
        z = _checks.depth_values(depth, len(uv))
        y = (uv[:, 1] - self.x0[1]) / self.K2[1, 1]
        x = (uv[:, 0] - self.x0[0] - self.K2[0, 1] * y) / self.K2[0, 0]
        return np.column_stack([x, y, z])

    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        return (self.cam_from_img(uv, depth) - self.t) @ self.R

    def raster_stage(self) -> tuple[np.ndarray, bool, np.ndarray]:
        """``[P; r3 t3]`` with P the affine matrix (w = 1), parallel along r3."""
        return np.vstack([self.matrix(), np.append(self.R[2], self.t[2])]), False, self.R[2].copy()

    def ray_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """Origin: ``R^T ((K2^-1 ((u, v) - x0), 0) - t)`` (depth 0); direction: r3."""
        Rt = self.R.T
        Kinv = np.linalg.inv(self.K2)
        Ao = np.column_stack([Rt[:, :2] @ Kinv, -(Rt[:, :2] @ (Kinv @ self.x0)) - Rt @ self.t])
        Ad = np.zeros((3, 3))
        Ad[:, 2] = self.R[2]
        return Ao, Ad

    def _repr_fields(self) -> str:
        return f"K2={self.K2.tolist()}, x0={self.x0.tolist()}"

    def _fields(self) -> dict[str, Any]:
        return {"K2": self.K2, "R": self.R, "t": self.t, "principal_point": self.x0}

    @classmethod
    def _builder(cls):
        """The constructor of the subclasses; for AffineCamera itself its parts (K2, R, t and
        the image offset), which its matrix constructor would recompute with other rounding."""
        if cls is not AffineCamera:
            return cls

        def build(K2, R, t, principal_point=(0.0, 0.0)):
            K2 = _checks.float_matrix(K2, "K2", (2, 2))
            if K2[1, 0] != 0 or not (K2[0, 0] > 0 and K2[1, 1] > 0):
                raise ValueError(f"K2 must be upper triangular with a positive diagonal, got {K2.tolist()}")
            return cls._from_parts(K2, R, t, principal_point)
        return build


_HIERARCHY = ("orthographic", "scaled_orthographic", "weak_perspective", "affine")


def _snapped_t(cam: AffineCamera, K2: np.ndarray) -> np.ndarray:
    """t of the camera whose K2 is snapped to its class's form: the image offset ``K2 t2`` kept."""
    return np.append(np.linalg.solve(K2, cam.K2 @ cam.t[:2]), cam.t[2])


def _decompose_affine(P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m1, m2 = P[0, :3], P[1, :3]
    n2 = np.linalg.norm(m2)
    if n2 == 0:
        raise ValueError("P's left 2x3 block must have rank 2 (an affine camera), its second row is 0")
    r2 = m2 / n2
    q = m1 - (m1 @ r2) * r2
    n1 = np.linalg.norm(q)
    if not n1 > 1e-12 * max(np.linalg.norm(m1), n2):
        raise ValueError("P's left 2x3 block must have rank 2 (an affine camera), its rows are parallel")
    r1 = q / n1
    K2 = np.array([[n1, m1 @ r2], [0.0, n2]])
    R = np.vstack([r1, r2, np.cross(r1, r2)])
    t2 = np.linalg.solve(K2, P[:2, 3])
    return K2, R, t2


class Orthographic(AffineCamera):
    """Orthographic camera ``P = [[r1, t1], [r2, t2], [0, 0, 0, 1]]`` (5 dof): ``(u, v) = (x, y)``
    with ``(x, y, z) = R X + t``; depth ``z``. One world unit is one pixel; ``principal_point``
    adds an image offset."""

    _affine_class = "orthographic"

    def __init__(self, R: Any = None, t: Any = None, *, principal_point: Any = (0.0, 0.0)) -> None:
        self._init_pose(np.eye(2), R, t, principal_point)

    @classmethod
    def _from_decomposition(cls, cam: AffineCamera) -> "Orthographic":
        return cls(cam.R, _snapped_t(cam, np.eye(2)))

    def _fields(self) -> dict[str, Any]:
        return {"R": self.R, "t": self.t, "principal_point": self.x0}

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["Orthographic"]:
        """One world unit a pixel: the unit ball is two pixels wide (scale clouds by the image)."""
        v = random_view(rng, width, height)
        return [cls(v["R"], v["t"], principal_point=(v["cx"], v["cy"]))]


class ScaledOrthographic(AffineCamera):
    """Scaled orthographic camera ``P = [[k r1, k t1], [k r2, k t2], [0, 0, 0, 1]]`` (6 dof):
    ``(u, v) = k (x, y)``, k > 0 pixels per world unit."""

    def __init__(self, R: Any = None, t: Any = None, k: float = 1.0, *,
                 principal_point: Any = (0.0, 0.0)) -> None:
        k = _checks.real_scalar(k, "k", positive=True)
        self._init_pose(np.diag([k, k]), R, t, principal_point)

    _affine_class = "scaled_orthographic"

    @classmethod
    def _from_decomposition(cls, cam: AffineCamera) -> "ScaledOrthographic":
        k = 0.5 * (cam.K2[0, 0] + cam.K2[1, 1])
        return cls(cam.R, _snapped_t(cam, np.diag([k, k])), k)

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["ScaledOrthographic"]:
        v = random_view(rng, width, height)
        return [cls(v["R"], v["t"], v["fx"] / v["dist"], principal_point=(v["cx"], v["cy"]))]

    @property
    def k(self) -> float:
        return float(self.K2[0, 0])

    def _fields(self) -> dict[str, Any]:
        return {"R": self.R, "t": self.t, "k": self.k, "principal_point": self.x0}


class WeakPerspective(AffineCamera):
    """Weak perspective camera ``P = diag(ax, ay, 1) [[r1, t1], [r2, t2], [0, 0, 0, 1]]`` (7 dof):
    ``(u, v) = (ax x, ay y)``, ``ax, ay > 0``."""

    def __init__(self, R: Any = None, t: Any = None, alpha_x: float = 1.0,
                 alpha_y: float = 1.0, *, principal_point: Any = (0.0, 0.0)) -> None:
        ax = _checks.real_scalar(alpha_x, "alpha_x", positive=True)
        ay = _checks.real_scalar(alpha_y, "alpha_y", positive=True)
        self._init_pose(np.diag([ax, ay]), R, t, principal_point)

    _affine_class = "weak_perspective"

    @classmethod
    def _from_decomposition(cls, cam: AffineCamera) -> "WeakPerspective":
        K2 = np.diag(np.diag(cam.K2))
        return cls(cam.R, _snapped_t(cam, K2), K2[0, 0], K2[1, 1])

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["WeakPerspective"]:
        v = random_view(rng, width, height)
        return [cls(v["R"], v["t"], v["fx"] / v["dist"], v["fy"] / v["dist"],
                    principal_point=(v["cx"], v["cy"]))]

    @property
    def alpha_x(self) -> float:
        return float(self.K2[0, 0])

    @property
    def alpha_y(self) -> float:
        return float(self.K2[1, 1])

    def _fields(self) -> dict[str, Any]:
        return {"R": self.R, "t": self.t, "alpha_x": self.alpha_x, "alpha_y": self.alpha_y,
                "principal_point": self.x0}

    @classmethod
    def from_pinhole(cls, camera: Pinhole, zbar: float) -> "WeakPerspective":
        """Zero-order approximation of a skew-free pinhole about mean depth ``zbar``:
        ``alpha = f / zbar``, principal point kept, same frame (equal to the pinhole on the plane
        z = zbar). For a pinhole with skew use ``AffineCamera.from_pinhole``."""
        if not isinstance(camera, Pinhole):
            raise TypeError(f"camera must be a Pinhole, got {type(camera).__name__}")
        if camera.skew != 0:
            raise ValueError("camera has skew: its zero-order approximation is a general "
                             "AffineCamera (AffineCamera.from_pinhole), not a weak perspective one")
        z = _checks.real_scalar(zbar, "zbar", positive=True)
        return cls(camera.R, camera.t, camera.fx / z, camera.fy / z,
                   principal_point=(camera.cx, camera.cy))
