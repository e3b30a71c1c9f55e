"""Camera geometry of a 3x4 projection matrix ``P = [M | p4]`` (Hartley & Zisserman, ch. 6).

All functions take ``P`` as a (3, 4) real array, work in float64 and validate their input
(``ValueError``/``TypeError`` naming the argument). Homogeneous points are returned as arrays with
the homogeneous coordinate last. Notation: ``m^i`` are the rows of ``M``, ``p_j`` the columns of
``P``, ``P^i`` its rows. Scale-invariant quantities are computed from ``P`` divided by its largest
entry, so that ``1e150 * P`` gives the same answers as ``P``.

* Centre and directions: :func:`camera_center` (null space by the four-determinant form:
  ``(C, 1)`` finite, ``(d, 0)`` at infinity), :func:`viewing_direction`, :func:`principal_axis`
  (``det(M) m^3``, towards the front), :func:`principal_point` (``M m^3``).
* Planes and points: :func:`principal_plane`, :func:`axis_planes`, :func:`column_points`
  (vanishing points of the axes, image of the origin), :func:`vanishing_point` (``M d``),
  :func:`vanishing_line` (``M^-T n``).
* Depth and back-projection: :func:`depth` (H&Z eq. 6.15), :func:`pseudo_inverse`
  (``P+ = P^T (P P^T)^-1``), :func:`back_project` (rays ``P+ x + lam C``; finite form
  ``M^-1 (mu x - p4)``).
* Decomposition: :func:`rq`, :func:`decompose` (``P ~ K [R | t]``, positive diagonal K,
  ``det R = +1``), :func:`classify` (finite / affine / infinite, ``SINGULAR_TOL``),
  :func:`affine_approximation` (``P_inf``, error ``(D / d0)(x_proj - x0)``).
* Poses: :func:`look_at`. Validation: :func:`as_projection_matrix` (rank 3, finite).

``tests/test_geometry.py`` checks each against the theory on random cameras, including the
large-focal-length equivalence (scaling K's first rows by N scales the image by N).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from . import _checks

#: A camera is at infinity when ``|det M| <= SINGULAR_TOL * prod(||m^i||)`` (a scale-free test).
SINGULAR_TOL = 1e-12


def as_projection_matrix(P: Any, name: str = "P") -> np.ndarray:
    """Validate a rank-3, finite (3, 4) matrix and return it as float64 (unscaled)."""
    P = _checks.float_matrix(P, name, (3, 4))
    peak = np.abs(P).max()
    s = np.linalg.svd(P / peak, compute_uv=False) if peak > 0 else np.zeros(3)
    if not s[2] > 1e-12 * s[0]:
        raise ValueError(f"{name} must have rank 3, got singular values {(s * peak).tolist()}")
    return P


def _unit(P: Any) -> np.ndarray:
    """A validated P divided by its largest entry: P is homogeneous, and every scale-invariant
    quantity below is computed from this copy so that no determinant or norm over- or
    underflows (``1e150 * P`` is the same camera as ``P``)."""
    P = as_projection_matrix(P)
    return P / np.abs(P).max()


def _singular_ratio(M: np.ndarray) -> float:
    M = M / np.abs(M).max()
    norms = np.linalg.norm(M, axis=1)
    if np.any(norms == 0):
        return 0.0
    return abs(np.linalg.det(M)) / float(np.prod(norms))


def classify(P: Any) -> Literal["finite", "affine", "infinite"]:
    """Classify a camera: ``"finite"`` (det M != 0), ``"affine"`` (last row (0, 0, 0, p34):
    the principal plane is the plane at infinity) or ``"infinite"`` (a non-affine camera at
    infinity: M singular, last row not of that form)."""
    P = _unit(P)
    M = P[:, :3]
    if _singular_ratio(M) > SINGULAR_TOL:
        return "finite"
    if np.all(M[2] == 0) or np.linalg.norm(M[2]) <= SINGULAR_TOL * np.linalg.norm(M):
        return "affine"
    return "infinite"


def _finite(P: Any, what: str, *, unit: bool = True) -> np.ndarray:
    """A validated finite camera, divided by its largest entry unless ``unit`` is False."""
    P = as_projection_matrix(P)
    if _singular_ratio(P[:, :3]) <= SINGULAR_TOL:
        raise ValueError(f"{what} needs a finite camera (det M != 0); P is a camera at infinity")
    return P / np.abs(P).max() if unit else P


def camera_center(P: Any) -> np.ndarray:
    """The camera centre C, the right null vector of P (``P @ C = 0``), by the determinant form

        C = (det[p2 p3 p4], -det[p1 p3 p4], det[p1 p2 p4], -det[p1 p2 p3]).

    Returns a homogeneous (4,) float64 vector: ``(C~, 1)`` for a finite camera (``C~ = -M^-1 p4``),
    ``(d, 0)`` with ``M d = 0`` and ``||d|| = 1`` for a camera at infinity (d oriented as the
    viewing direction, see :func:`viewing_direction`).
    """
    P = _unit(P)
    cols = [P[:, j] for j in range(4)]

    def det(i: int, j: int, k: int) -> float:
        return float(np.linalg.det(np.column_stack([cols[i], cols[j], cols[k]])))

    C = np.array([det(1, 2, 3), -det(0, 2, 3), det(0, 1, 3), -det(0, 1, 2)])
    if _singular_ratio(P[:, :3]) > SINGULAR_TOL:
        return C / C[3]
    return np.append(viewing_direction(P), 0.0)


def viewing_direction(P: Any) -> np.ndarray:
    """Unit direction of the parallel viewing rays of a camera at infinity (the null vector d of
    M), oriented along ``m^1 x m^2`` (for an affine camera ``P = [K2 R2 | t; 0 1]`` this is the
    camera's z axis ``r1 x r2``). Falls back to ``m^3 x m^1`` then ``m^2 x m^3`` when the first
    rows are parallel."""
    P = _unit(P)
    M = P[:, :3]
    if _singular_ratio(M) > SINGULAR_TOL:
        raise ValueError("viewing_direction needs a camera at infinity (det M == 0); "
                         "a finite camera has a centre, see camera_center")
    scale = np.linalg.norm(M) ** 2
    for a, b in ((0, 1), (2, 0), (1, 2)):
        d = np.cross(M[a], M[b])
        if np.linalg.norm(d) > 1e-12 * scale:
            return d / np.linalg.norm(d)
    raise ValueError("P's left 3x3 block has rank < 2: not a camera")  # unreachable for rank-3 P


def principal_plane(P: Any) -> np.ndarray:
    """The principal plane ``P^3`` (the last row), a homogeneous plane (4,): points on it map to
    the line at infinity."""
    return as_projection_matrix(P)[2].copy()


def axis_planes(P: Any) -> tuple[np.ndarray, np.ndarray]:
    """The axis planes ``P^1`` and ``P^2``: the planes through the centre that map to the image
    lines x = 0 and y = 0."""
    P = as_projection_matrix(P)
    return P[0].copy(), P[1].copy()


def principal_point(P: Any) -> np.ndarray:
    """The principal point ``x0 = M m^3`` in pixels, shape (2,): the image of the principal axis
    (H&Z 6.2.1), the foot of the perpendicular from the centre to the image plane for a finite
    camera. For a non-affine camera at infinity ``M m^3`` is still defined: the vanishing point
    of the principal plane's normal direction. Undefined (ValueError) for affine cameras, whose
    principal plane is the plane at infinity."""
    P = _unit(P)
    M = P[:, :3]
    x0 = M @ M[2]
    if x0[2] == 0 or np.linalg.norm(M[2]) <= SINGULAR_TOL * np.linalg.norm(M):
        raise ValueError("the principal point is undefined for an affine camera (m^3 = 0)")
    return x0[:2] / x0[2]


def principal_axis(P: Any) -> np.ndarray:
    """The principal axis vector ``v = det(M) m^3`` normalised to unit length: the direction from
    the centre towards the front of a finite camera, invariant to the scale (and sign) of P."""
    P = _finite(P, "principal_axis")
    M = P[:, :3]
    v = np.linalg.det(M) * M[2]
    return v / np.linalg.norm(v)


def column_points(P: Any) -> np.ndarray:
    """The columns of P as homogeneous image points, shape (4, 3): rows 0-2 are the vanishing
    points of the world x, y and z axes, row 3 is the image of the world origin."""
    return as_projection_matrix(P).T.copy()


def _homogeneous(X: Any, name: str = "X") -> tuple[np.ndarray, bool]:
    a = _checks.numeric_array(X, name, "a real array of shape (N, 3) or (N, 4)").astype(np.float64)
    one = a.ndim == 1
    a = np.atleast_2d(a)
    if a.ndim != 2 or a.shape[1] not in (3, 4):
        raise ValueError(f"{name} must have shape (N, 3) or (N, 4) (homogeneous), got {np.shape(X)}")
    if a.shape[1] == 3:
        a = np.column_stack([a, np.ones(len(a))])
    return a, one


def depth(P: Any, X: Any) -> np.ndarray:
    """Depth of points in front of a finite camera (H&Z eq. 6.15):

        depth(X; P) = sign(det M) * w / (T * ||m^3||),   (x, y, w) = P X,  X = (X, Y, Z, T).

    Equal to the camera z coordinate for ``P = K [R | t]``; positive in front of the camera.

    Args:
        P: (3, 4) finite camera.
        X: (N, 3) Euclidean or (N, 4) homogeneous points (or a single point).
    Returns:
        (N,) float64 (a float for a single point); NaN for non-finite points.
    """
    P = _finite(P, "depth")
    Xh, one = _homogeneous(X)
    M = P[:, :3]
    w = Xh @ P[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.sign(np.linalg.det(M)) * w / (Xh[:, 3] * np.linalg.norm(M[2]))
    return float(d[0]) if one else d


def pseudo_inverse(P: Any) -> np.ndarray:
    """The pseudo-inverse ``P+ = P^T (P P^T)^-1``, shape (4, 3), with ``P @ P+ = I``."""
    P = as_projection_matrix(P)
    return P.T @ np.linalg.inv(P @ P.T)


def back_project(P: Any, x: Any) -> tuple[np.ndarray, np.ndarray]:
    """Back-project image points to rays ``X(s) = origin + s * direction``.

    The ray is the line through ``P+ x`` and the centre C (``X(lam) = P+ x + lam C``, H&Z 6.2.2).
    For a finite camera the origin is the centre ``C~ = -M^-1 p4`` and the direction
    ``M^-1 x`` (the finite-camera form ``X(mu) = (M^-1 (mu x - p4), 1)``), oriented towards the
    front. For a camera at infinity the origin is ``P+ x`` dehomogenised and the direction is the
    viewing direction d.

    Args:
        P: (3, 4) camera.
        x: (N, 2) pixel coordinates.
    Returns:
        origin (N, 3), direction (N, 3) unit vectors, float64.
    """
    P = _unit(P)
    x = _checks.image_coords(x, "x", 2)
    if not np.all(np.isfinite(x)):
        raise ValueError("x must be finite pixel coordinates")
    xh = np.column_stack([x, np.ones(len(x))])
    M = P[:, :3]
    if _singular_ratio(M) > SINGULAR_TOL:
        C = -np.linalg.solve(M, P[:, 3])
        d = np.linalg.solve(M, xh.T).T
        d *= np.sign(np.linalg.det(M) * (d @ M[2]))[:, None]
        return np.broadcast_to(C, d.shape).copy(), d / np.linalg.norm(d, axis=1, keepdims=True)
    X = xh @ pseudo_inverse(P).T
    with np.errstate(divide="ignore", invalid="ignore"):
        origin = X[:, :3] / X[:, 3:4]
    d = viewing_direction(P)
    return origin, np.broadcast_to(d, origin.shape).copy()


def rq(M: Any) -> tuple[np.ndarray, np.ndarray]:
    """RQ decomposition ``M = U Q`` of a (3, 3) matrix with U upper triangular with a
    non-negative diagonal and Q orthogonal."""
    M = _checks.float_matrix(M, "M", (3, 3))
    J = np.eye(3)[::-1]
    Q, U = np.linalg.qr((J @ M).T)
    U = J @ U.T @ J
    Q = J @ Q.T
    S = np.diag(np.where(np.diag(U) < 0, -1.0, 1.0))
    return U @ S, S @ Q


def decompose(P: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decompose a finite camera ``P ~ K [R | t]`` (equality up to a non-zero scale).

    RQ-factorises M (after fixing the sign of P so that det M > 0) into K upper triangular with a
    positive diagonal and ``K[2, 2] = 1``, and R a rotation (det +1); ``t = K^-1 p4 / scale``, so
    that ``t = -R C~``.

    Returns:
        K (3, 3), R (3, 3), t (3,), float64.
    """
    P = _finite(P, "decompose")
    P = P * np.sign(np.linalg.det(P[:, :3]))
    K, R = rq(P[:, :3])
    lam = K[2, 2]
    K = K / lam
    t = np.linalg.solve(K, P[:, 3]) / lam
    K[1, 0] = K[2, 0] = K[2, 1] = 0.0
    K[2, 2] = 1.0
    return K, R, t


def vanishing_point(P: Any, direction: Any) -> np.ndarray:
    """Image of the point at infinity of a world direction: ``v = M d`` (homogeneous, (3,) or
    (N, 3)); divide by the last coordinate for pixels (zero for directions parallel to the image
    plane)."""
    P = as_projection_matrix(P)
    d = _checks.numeric_array(direction, "direction", "a real array of shape (3,) or (N, 3)")
    d = d.astype(np.float64)
    if d.shape[-1:] != (3,) or d.ndim > 2:
        raise ValueError(f"direction must have shape (3,) or (N, 3), got {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ValueError("direction must be finite")
    if np.any(np.abs(d).max(axis=-1) == 0):
        raise ValueError("direction must be non-zero (the zero vector is no direction)")
    return d @ P[:, :3].T


def vanishing_line(P: Any, normal: Any) -> np.ndarray:
    """Vanishing line of planes with normal n for a finite camera: ``l = M^-T n`` (homogeneous
    image line (3,); ``l . v = 0`` for the vanishing point v of every direction in the plane)."""
    P = _finite(P, "vanishing_line", unit=False)
    n = _checks.float_matrix(normal, "normal", (3,))
    if not np.abs(n).max() > 0:
        raise ValueError("normal must be non-zero")
    return np.linalg.solve(P[:, :3].T, n)


def affine_approximation(P: Any, zbar: float | None = None) -> np.ndarray:
    """The affine camera ``P_inf`` approximating a finite camera (H&Z 6.3.1), exact on the plane
    at depth ``zbar`` parallel to the principal plane:

        P = K [R | t]  ->  P_inf = K [r^1 t1; r^2 t2; 0 0 0 zbar].

    ``zbar`` defaults to ``d0 = t3``, the depth of the world origin (H&Z's choice). For a point at
    depth ``zbar + D`` the image error is ``x_affine - x_proj = (D / zbar) (x_proj - x0)``.

    The reference plane must lie in front of the camera: ``zbar > 0`` (ValueError otherwise,
    also when the default ``d0`` is not positive: the world origin is on or behind the principal
    plane; pass ``zbar`` then).
    """
    K, R, t = decompose(P)
    if zbar is None:
        if not t[2] > 0:
            raise ValueError(f"zbar defaults to d0 = t3, the depth of the world origin, which is "
                             f"{t[2]:.6g}: not in front of the camera; pass zbar > 0")
        z = t[2]
    else:
        z = _checks.real_scalar(zbar, "zbar", positive=True)
    A = np.zeros((3, 4))
    A[:2, :3] = R[:2]
    A[:2, 3] = t[:2]
    A[2, 3] = z
    return K @ A


def look_at(eye: Any, target: Any, up: Any = (0.0, 1.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Pose of a camera at ``eye`` looking at ``target``: camera z along ``target - eye``, camera
    y (down) along ``-up`` made orthogonal to z, x = y cross z.

    Returns:
        R (3, 3) world-to-camera rotation and t (3,) with ``X_cam = R X + t``.
    """
    eye = _checks.float_matrix(eye, "eye", (3,))
    target = _checks.float_matrix(target, "target", (3,))
    up = _checks.float_matrix(up, "up", (3,))
    z = target - eye
    if not np.linalg.norm(z) > 0:
        raise ValueError("target must differ from eye")
    z = z / np.linalg.norm(z)
    y = -(up - (up @ z) * z)
    if not np.linalg.norm(y) > 1e-12 * np.linalg.norm(up):
        raise ValueError("up must not be parallel to the viewing direction")
    y = y / np.linalg.norm(y)
    R = np.vstack([np.cross(y, z), y, z])
    return R, -R @ eye
