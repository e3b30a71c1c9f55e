"""Argument validation shared by the camera models, the reference and the public API.

Every check raises ``TypeError`` (wrong kind of object, dtype) or ``ValueError`` (wrong shape or
value) with a message that names the argument and says what was expected. Nothing here uses
``assert``.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np


def _describe(x: Any) -> str:
    if isinstance(x, np.ndarray):
        return f"array of shape {x.shape} and dtype {x.dtype}"
    return f"{type(x).__name__}"


def float_matrix(x: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A finite float64 array of exactly ``shape`` (a copy, read-only). Integer and float inputs
    are accepted; strings, bools, objects and complex numbers are not."""
    raw = numeric_array(x, name, f"a real array of shape {shape}")
    a = np.array(raw, dtype=np.float64, copy=True)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    a.setflags(write=False)
    return a


def numeric_array(x: Any, name: str, what: str) -> np.ndarray:
    """``x`` as a numpy array of an integer or floating dtype (TypeError otherwise)."""
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be {what}, got {_describe(x)}") from None
    if raw.dtype.kind == "c":
        raise TypeError(f"{name} must be real, got a complex array")
    if raw.dtype.kind not in "fiu":
        raise TypeError(f"{name} must be {what}, got {_describe(raw)}")
    return raw


def real_scalar(x: Any, name: str, *, positive: bool = False, nonzero: bool = False,
                nonnegative: bool = False) -> float:
    """A finite Python float with optional sign constraints."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (numbers.Real, np.floating, np.integer)):
        if isinstance(x, np.ndarray) and x.shape == () and x.dtype.kind in "fiu":
            x = x.item()
        else:
            raise TypeError(f"{name} must be a real number, got {_describe(x)}")
    v = float(x)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if positive and not v > 0:
        raise ValueError(f"{name} must be > 0, got {v}")
    if nonnegative and not v >= 0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    if nonzero and v == 0:
        raise ValueError(f"{name} must be non-zero, got {v}")
    return v


def positive_int(x: Any, name: str, *, maximum: int | None = None) -> int:
    """A Python int >= 1 (bools and floats are rejected)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (numbers.Integral, np.integer)):
        raise TypeError(f"{name} must be an integer, got {_describe(x)} ({x!r})")
    v = int(x)
    if v < 1:
        raise ValueError(f"{name} must be >= 1, got {v}")
    if maximum is not None and v > maximum:
        raise ValueError(f"{name} must be <= {maximum}, got {v}")
    return v


def rotation(x: Any, name: str = "R", dim: int = 3, tol: float = 1e-9) -> np.ndarray:
    """A proper rotation matrix (orthonormal within ``tol``, determinant +1)."""
    r = float_matrix(x, name, (dim, dim))
    err = np.abs(r @ r.T - np.eye(dim)).max()
    if err > tol:
        raise ValueError(f"{name} must be orthonormal (R @ R.T == I), deviation {err:.3g} > {tol:g}")
    if np.linalg.det(r) < 0:
        raise ValueError(f"{name} must be a rotation with det +1, got det {np.linalg.det(r):.6g}")
    return r


def flag(x: Any, name: str) -> bool:
    """A bool (Python or numpy)."""
    if not isinstance(x, (bool, np.bool_)):
        raise TypeError(f"{name} must be a bool, got {type(x).__name__}")
    return bool(x)


def near_far(near: Any, far: Any) -> tuple[float, float]:
    """Depth clip range; ``None`` means unbounded on that side. Infinite bounds are allowed."""
    lo = -np.inf if near is None else _bound(near, "near")
    hi = np.inf if far is None else _bound(far, "far")
    if not lo <= hi:
        raise ValueError(f"near must be <= far, got near={lo}, far={hi}")
    return lo, hi


def _bound(x: Any, name: str) -> float:
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{name} must be a real number or None, got {_describe(x)}")
    v = float(x)
    if np.isnan(v):
        raise ValueError(f"{name} must not be NaN")
    return v


def radius(x: Any) -> float:
    return real_scalar(x, "radius", nonnegative=True)


def points_array(x: Any, name: str = "points", dim: int = 3) -> np.ndarray:
    """An (N, dim) floating-point numpy array: float32 and float64 kept, float16 converted to
    float32 (exactly); lists and tuples become float64. Wider floats (longdouble) are refused
    (TypeError): float64 would round them.

    Non-finite coordinates are allowed: such points are never rendered.
    """
    if isinstance(x, np.ndarray):
        a = x
    elif isinstance(x, (list, tuple)):
        raw = numeric_array(x, name, f"a floating-point array of shape (N, {dim})")
        if raw.dtype.kind == "f" and raw.dtype.itemsize > 8:
            a = raw  # refused below
        else:
            a = raw.astype(np.float64)
        if a.size == 0:
            a = a.reshape(0, dim)
    else:
        raise TypeError(f"{name} must be a floating-point array of shape (N, {dim}), got {_describe(x)}")
    if a.dtype.kind != "f":
        raise TypeError(f"{name} must have a floating-point dtype (float16, float32 or float64), got {a.dtype}")
    if a.dtype.itemsize > 8:
        raise TypeError(f"{name} must have dtype float16, float32 or float64, got {a.dtype} "
                        "(float64 would round it: convert explicitly if that is meant)")
    if a.ndim != 2 or a.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}), got {a.shape}")
    if a.dtype.itemsize == 2:
        a = a.astype(np.float32)
    elif a.dtype not in (np.float32, np.float64):
        a = a.astype(np.float64)  # a longdouble of float64's width
    return a


def image_coords(x: Any, name: str, dim: int) -> np.ndarray:
    """Image coordinates: (N, 2) for 2D images, (N,) for the 1D line camera; float64."""
    a = numeric_array(x, name, "a real array").astype(np.float64)
    if dim == 1:
        if a.ndim != 1:
            raise ValueError(f"{name} must have shape (N,) for a line camera, got {a.shape}")
    elif a.ndim != 2 or a.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}), got {a.shape}")
    return a


def depth_values(x: Any, n: int, name: str = "depth") -> np.ndarray:
    a = numeric_array(x, name, "real")
    a = np.broadcast_to(a.astype(np.float64), (n,)) if a.ndim == 0 else a.astype(np.float64)
    if a.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got {a.shape}")
    return a


def faces_array(faces: Any, n_vertices: int, arity: int = 3, name: str = "faces") -> np.ndarray:
    """An (F, arity) int64 array with every entry in [0, n_vertices)."""
    if isinstance(faces, (list, tuple)):
        try:
            f = np.asarray(faces)
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be an integer array of shape (F, {arity})") from None
        if f.size == 0:
            f = f.reshape(0, arity).astype(np.int64)
    elif isinstance(faces, np.ndarray):
        f = faces
    else:
        raise TypeError(f"{name} must be an integer array of shape (F, {arity}), got {_describe(faces)}")
    if f.dtype.kind not in "iu":
        raise TypeError(f"{name} must have an integer dtype, got {f.dtype}")
    if f.ndim != 2 or f.shape[1] != arity:
        raise ValueError(f"{name} must have shape (F, {arity}), got {f.shape}")
    if f.size:
        lo, hi = int(f.min()), int(f.max())
        if lo < 0 or hi >= n_vertices:
            raise ValueError(
                f"{name} must index vertices in [0, {n_vertices}), got values in [{lo}, {hi}]")
    return f.astype(np.int64, copy=False)
