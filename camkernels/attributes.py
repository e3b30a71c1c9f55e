"""Per-pixel attributes of mesh renders: ``interpolate`` (any per-vertex attribute: colours, UV,
normals, object coordinates), ``face_values`` (per-face attributes) and ``normals`` (geometric or
interpolated vertex normals, world or camera frame, facing the camera).

Every function takes the ``MeshBuffers`` of ``render_mesh`` (or the reference) and the mesh's
faces; empty pixels (``face == -1``) get ``fill`` (never the last face's value, which numpy's
``values[face]`` would give). Buffers may be numpy or Warp arrays (Warp ones are read back);
interpolation runs on the Warp kernel of ``kernels/attributes.py`` on the CPU, in float32 like
the barycentrics: ``sum_j bary[..., j] * attribute[faces[face, j]]`` in vertex order. Results are
numpy arrays.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _arrays
from .results import MeshBuffers


def _mesh_buffers(buffers: Any) -> MeshBuffers:
    if not isinstance(buffers, MeshBuffers):
        raise TypeError(f"buffers must be the MeshBuffers of render_mesh, got {type(buffers).__name__}")
    return buffers


def _numpy(x: Any) -> np.ndarray:
    return x.numpy() if hasattr(x, "numpy") and not isinstance(x, np.ndarray) else np.asarray(x)


def interpolate(buffers: Any, faces: Any, attribute: Any, *, fill: Any = 0.0) -> np.ndarray:
    """The per-vertex ``attribute`` at every pixel: float32 ``(*face.shape, C)`` (``C`` = 1 kept
    for a 1D attribute: ``(*face.shape,)``), ``fill`` (scalar or (C,)) where the pixel is empty.

    Args:
        buffers: ``MeshBuffers`` (numpy or Warp arrays).
        faces: (F, 3) int (the faces rendered; (F, 2) segments for the line camera).
        attribute: (V,) or (V, C) numbers, one row per vertex.
    """
    b = _mesh_buffers(buffers)
    wp = _arrays.warp()
    face = _numpy(b.face).astype(np.int64)
    bary = _numpy(b.bary).astype(np.float32)
    F = np.asarray(faces)
    if F.ndim != 2 or F.shape[1] not in (2, 3) or not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"faces must be an (F, 3) or (F, 2) integer array, got {F.dtype} {F.shape}")
    A = np.asarray(attribute, dtype=np.float32)
    flat = A.ndim == 1
    A = A[:, None] if flat else A
    if A.ndim != 2 or len(A) == 0:
        raise ValueError(f"attribute must be (V,) or (V, C) with V >= 1, got shape {np.shape(attribute)}")
    if bary.shape[-1] < F.shape[1]:
        raise ValueError(f"faces have {F.shape[1]} vertices but the buffers {bary.shape[-1]} barycentrics")
    hit = face[face >= 0]
    if hit.size and hit.max() >= len(F):
        raise ValueError(f"faces: the buffers name face {int(hit.max())}, but faces has {len(F)} rows")
    if F.size and (F.min() < 0 or F.max() >= len(A)):
        raise ValueError(f"attribute has {len(A)} rows, but faces index vertex {int(F.max())}")
    fv = np.broadcast_to(np.asarray(fill, np.float32), (A.shape[1],)).copy()
    dev = "cpu"
    P = face.size
    out = wp.empty((P, A.shape[1]), dtype=wp.float32, device=dev)
    from .kernels import attributes as ka

    wp.launch(ka.interpolate, dim=P, device=dev,
              inputs=[wp.array(face.ravel(), dtype=wp.int64, device=dev),
                      wp.array(bary.reshape(P, -1)[:, :F.shape[1]].copy(), dtype=wp.float32, device=dev),
                      wp.array(F.astype(np.int32), dtype=wp.int32, device=dev),
                      wp.array(A, dtype=wp.float32, device=dev), wp.array(fv, dtype=wp.float32, device=dev), out])
    res = out.numpy().reshape(*face.shape, A.shape[1])
    return res[..., 0] if flat else res


def face_values(buffers: Any, values: Any, *, fill: Any = 0) -> np.ndarray:
    """``values[face]`` at every pixel (per-face attributes: ids, classes, colours), ``fill`` where
    empty: shape ``(*face.shape, *values.shape[1:])``."""
    face = _numpy(_mesh_buffers(buffers).face).astype(np.int64)
    v = np.asarray(values)
    if v.ndim == 0 or len(v) == 0:
        raise ValueError(f"values must have one row per face, got shape {v.shape}")
    if face.size and face.max() >= len(v):
        raise ValueError(f"values has {len(v)} rows, but the buffers name face {int(face.max())}")
    out = np.empty(face.shape + v.shape[1:], dtype=np.result_type(v.dtype, np.asarray(fill).dtype))
    out[...] = fill
    hit = face >= 0
    out[hit] = v[face[hit]]
    return out


def normals(buffers: Any, vertices: Any, faces: Any, camera: Any, *, kind: str = "face",
            frame: str = "world", fill: float = 0.0) -> np.ndarray:
    """Unit normals at every pixel, float32 ``(*face.shape, 3)``, ``fill`` where empty, turned to
    face the camera (against the pixel's viewing direction).

    Args:
        kind: "face" (geometric: the face's plane) or "vertex" (area-weighted vertex normals,
            interpolated and renormalised).
        frame: "world", or "camera" (the camera's rotation ``R``; models with a pose only).
        camera: the camera that rendered the buffers (one camera, not a batch).
    """
    if kind not in ("face", "vertex"):
        raise ValueError(f"kind must be 'face' or 'vertex', got {kind!r}")
    if frame not in ("world", "camera"):
        raise ValueError(f"frame must be 'world' or 'camera', got {frame!r}")
    if isinstance(camera, (list, tuple)):
        raise ValueError("camera: normals takes one camera (render and call it per camera)")
    if frame == "camera" and not hasattr(camera, "R"):
        raise ValueError(f"frame='camera' needs a camera with a rotation R; {type(camera).__name__} has none")
    b = _mesh_buffers(buffers)
    if np.ndim(b.face) != 2:
        raise ValueError(f"buffers: normals takes one camera's 2D image, got face of shape {np.shape(b.face)}")
    V = np.asarray(vertices, np.float64)
    F = np.asarray(faces)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"normals need (V, 3) vertices and (F, 3) faces, got {V.shape} and {F.shape}")
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    if kind == "face":
        n = face_values(b, fn, fill=0.0)
    else:
        vn = np.zeros_like(V)
        for j in range(3):
            np.add.at(vn, F[:, j], fn)
        n = interpolate(b, F, vn.astype(np.float32)).astype(np.float64)
    face = _numpy(b.face)
    hit = face >= 0
    n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)
    h, w = face.shape[-2:]
    uv = np.column_stack([(np.indices((h, w))[1].ravel() + 0.5), (np.indices((h, w))[0].ravel() + 0.5)])
    depth = _numpy(b.depth).astype(np.float64).reshape(-1)
    sel = hit.reshape(-1)
    view = np.zeros((h * w, 3))
    if sel.any():  # the viewing direction: where the point seen moves as depth grows
        d = depth[sel]
        eps = 1e-6 * (1.0 + np.abs(d))
        view[sel] = camera.back_project(uv[sel], d + eps) - camera.back_project(uv[sel], d)
    view = view.reshape(*face.shape, 3)
    flip = np.sum(n * view, axis=-1) > 0
    n = np.where(flip[..., None], -n, n)
    if frame == "camera":
        n = n @ np.asarray(camera.R).T
    n = n.astype(np.float32)
    n[~hit] = fill
    return n
