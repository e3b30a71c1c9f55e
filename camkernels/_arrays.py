"""Inputs (numpy, Warp arrays, DLPack tensors such as torch) to Warp arrays, and outputs back."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _checks

def warp():
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    return wp


def device_of(x: Any) -> str | None:
    """The Warp device name an input array lives on, or None for host (numpy) data."""
    wp = warp()
    if isinstance(x, wp.array):
        return str(x.device)
    if isinstance(x, np.ndarray) or isinstance(x, (list, tuple)):
        return None
    if hasattr(x, "__dlpack_device__"):
        try:
            kind, index = x.__dlpack_device__()
        except Exception:  # noqa: BLE001 - not a usable DLPack producer: treat as host data
            return None
        if int(kind) in (2, 3, 13):  # kDLCUDA, kDLCUDAHost, kDLCUDAManaged
            return f"cuda:{int(index)}"
        return "cpu"
    return None


def resolve_device(device: Any, x: Any) -> str:
    wp = warp()
    if device is None:
        device = device_of(x) or "cpu"
    try:
        return str(wp.get_device(device))
    except (RuntimeError, ValueError, TypeError) as e:
        raise ValueError(f"device must be a Warp device such as 'cpu' or 'cuda:0', got {device!r} "
                         f"({e})") from None


def points_input(x: Any, dim: int, name: str = "points"):
    """A 2D float32/float64 array (N, dim): numpy arrays are validated and kept on the host,
    Warp arrays and DLPack tensors (torch, ...) are wrapped without copying."""
    wp = warp()
    if isinstance(x, (np.ndarray, list, tuple)):
        return np.ascontiguousarray(_checks.points_array(x, name, dim))
    if not isinstance(x, wp.array):
        if not hasattr(x, "__dlpack__"):
            raise TypeError(f"{name} must be a numpy array, a Warp array or a DLPack tensor "
                            f"(e.g. torch) of shape (N, {dim}), got {type(x).__name__}")
        try:
            x = wp.from_dlpack(x)
        except Exception as e:  # noqa: BLE001 - report what the producer said
            raise TypeError(f"{name} could not be shared through DLPack: {e}") from None
    if x.dtype in (wp.vec3f, wp.vec3d, wp.vec2f, wp.vec2d) and x.ndim == 1:
        n_comp = x.dtype._length_
        scalar = wp.float32 if x.dtype in (wp.vec3f, wp.vec2f) else wp.float64
        size = 4 if scalar == wp.float32 else 8
        if n_comp != dim:
            raise ValueError(f"{name} must have shape (N, {dim}), got {x.shape[0]} vectors of {n_comp}")
        x = wp.array(ptr=x.ptr, dtype=scalar, shape=(x.shape[0], dim),
                     strides=(x.strides[0], size), device=x.device, copy=False)
    if x.dtype not in (wp.float32, wp.float64):
        raise TypeError(f"{name} must have dtype float32 or float64, got {wp.types.type_repr(x.dtype)}")
    if x.ndim != 2 or x.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}), got {tuple(x.shape)}")
    return x


def rows(x: Any, start: int, stop: int, device: str):
    """Rows [start, stop) of a points input as a Warp array on ``device``."""
    wp = warp()
    if isinstance(x, np.ndarray):
        dt = wp.float32 if x.dtype == np.float32 else wp.float64
        # shared with numpy on the CPU; one host-to-device copy per chunk on a GPU
        return wp.array(x[start:stop], dtype=dt, device=device, copy=not device.startswith("cpu"))
    if stop <= start:  # Warp arrays refuse empty slices
        return wp.empty((0, x.shape[1]), dtype=x.dtype, device=device)
    part = x if start == 0 and stop == x.shape[0] else x[start:stop]  # slicing costs host time
    if str(part.device) != device:
        part = wp.clone(part, device=device)
    return part


def n_rows(x: Any) -> int:
    return int(x.shape[0])


def finish(a, shape: tuple[int, ...], as_numpy: bool):
    """A kernel output as a read-only numpy array (or a Warp array) of ``shape``."""
    if not as_numpy:
        return a.reshape(shape) if tuple(a.shape) != shape else a
    out = a.numpy().reshape(shape)
    out.setflags(write=False)
    return out
