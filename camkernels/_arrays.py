"""Inputs (numpy, Warp arrays, DLPack tensors such as torch) to Warp arrays, and outputs back."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _checks

#: Warp keeps an array's shape and byte strides as int32 (``array_t`` in warp/native/array.h; the
#: Python side stores a larger stride into its c_int32 without complaint, and kernels then index a
#: wrapped address): every array handed to a kernel or returned has each below 2**31. Numpy inputs
#: may be larger, they are handed over in slices; so are DLPack tensors that slice (torch, JAX,
#: CuPy) with more than ``MAX_ROWS`` rows.
MAX_ROWS = 2**31 - 1
#: Largest byte stride a Warp array holds (see ``MAX_ROWS``).
MAX_STRIDE = 2**31 - 1


def warp():
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    return wp


def contiguous_strides(shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    """The byte strides of a C-contiguous array of ``shape``."""
    strides, s = [], itemsize
    for d in reversed(shape):
        strides.append(s)
        s *= d
    return tuple(reversed(strides))


def fits(shape: tuple[int, ...], itemsize: int) -> bool:
    """Whether a C-contiguous Warp array of ``shape`` has every size and byte stride in int32."""
    return (all(d <= MAX_ROWS for d in shape)
            and all(s <= MAX_STRIDE for s in contiguous_strides(shape, itemsize)))


def leading_one(a):
    """A view of Warp array ``a`` with a leading axis of length 1 and byte stride 0 (so a
    per-camera output fits a kernel's batch argument whatever its size; internal only)."""
    wp = warp()
    v = wp.array(ptr=a.ptr, dtype=a.dtype, shape=(1,) + tuple(a.shape), strides=(0,) + tuple(a.strides),
                 capacity=a.capacity, device=a.device, copy=False)
    v._ref = a  # keeps a's memory alive, as Warp's own views do
    return v


def device_of(x: Any) -> str | None:
    """The Warp device name an input array lives on, or None for host (numpy) data."""
    wp = warp()
    if isinstance(x, _Sliced):
        x = x.source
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


class _Sliced:
    """A DLPack tensor of more than ``MAX_ROWS`` rows (more than a Warp array holds), shared one
    slice of rows at a time (``rows``)."""

    def __init__(self, source: Any, n: int, dim: int, name: str) -> None:
        self.source, self.dim, self.name = source, dim, name
        self.shape = (n, dim)
        first = self._share(0, 1)  # the dtype, shape and strides, checked on one row
        self.dtype = first.dtype

    def _share(self, start: int, stop: int):
        return _warp_points(_from_dlpack(self.source[start:stop], self.name), self.dim, self.name)


def _from_dlpack(x: Any, name: str):
    wp = warp()
    try:
        return wp.from_dlpack(x)
    except Exception as e:  # noqa: BLE001 - report what the producer said
        raise TypeError(f"{name} could not be shared through DLPack: {e}") from None


def points_input(x: Any, dim: int, name: str = "points"):
    """A 2D float32/float64 array (N, dim): numpy arrays are validated and kept on the host
    (float16 converted exactly to float32), Warp arrays and DLPack tensors (torch, ...) are
    wrapped without copying (float16 ones are converted exactly to a float32 copy); a DLPack
    tensor of more than ``MAX_ROWS`` rows that slices (torch, JAX, CuPy) is shared per slice."""
    wp = warp()
    if isinstance(x, (np.ndarray, list, tuple)):
        return np.ascontiguousarray(_checks.points_array(x, name, dim))
    if not isinstance(x, wp.array):
        if not hasattr(x, "__dlpack__"):
            raise TypeError(f"{name} must be a numpy array, a Warp array or a DLPack tensor "
                            f"(e.g. torch) of shape (N, {dim}), got {type(x).__name__}")
        shape = getattr(x, "shape", None)
        try:
            n = int(shape[0]) if len(shape) == 2 else 0
        except (TypeError, ValueError, IndexError):
            n = 0
        if n > MAX_ROWS and hasattr(x, "__getitem__"):
            if int(shape[1]) != dim:
                raise ValueError(f"{name} must have shape (N, {dim}), got {tuple(shape)}")
            return _Sliced(x, n, dim, name)
        x = _from_dlpack(x, name)
    return _warp_points(x, dim, name)


def _warp_points(x, dim: int, name: str):
    """A Warp array of points as a validated (N, dim) float32/float64 Warp array (shared, or a
    float32 copy of float16 points)."""
    wp = warp()
    if wp.types.type_is_vector(x.dtype) and x.ndim == 1:
        n_comp = x.dtype._length_
        scalar = x.dtype._wp_scalar_type_
        if n_comp != dim:
            raise ValueError(f"{name} must have shape (N, {dim}), got {x.shape[0]} vectors of {n_comp}")
        if scalar in (wp.float16, wp.float32, wp.float64):
            x = wp.array(ptr=x.ptr, dtype=scalar, shape=(x.shape[0], dim),
                         strides=(x.strides[0], wp.types.type_size_in_bytes(scalar)),
                         device=x.device, copy=False)
    if x.dtype not in (wp.float16, wp.float32, wp.float64):
        raise TypeError(f"{name} must have dtype float16, float32 or float64, got "
                        f"{wp.types.type_repr(x.dtype)}")
    if x.ndim != 2 or x.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}), got {tuple(x.shape)}")
    if any(abs(s) > MAX_STRIDE for s in x.strides):
        raise ValueError(f"{name}: byte strides {tuple(x.strides)} reach 2**31, which Warp cannot "
                         "index (its strides are int32): pass a contiguous array")
    if x.dtype == wp.float16:  # exact; Warp's own cast kernel, on the array's device
        half, x = x, wp.empty(tuple(x.shape), dtype=wp.float32, device=x.device)
        if x.shape[0]:
            wp.utils.array_cast(half, x)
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
    if isinstance(x, _Sliced):
        part = x._share(start, stop)
    else:
        part = x if start == 0 and stop == x.shape[0] else x[start:stop]  # slicing costs host time
    if str(part.device) != device:
        part = wp.clone(part, device=device)
    return part


def n_rows(x: Any) -> int:
    return int(x.shape[0])


def check_output(shape: tuple[int, ...], itemsize: int, what: str) -> None:
    """ValueError unless a Warp result of ``shape`` fits Warp's int32 strides (``fits``)."""
    if not fits(shape, itemsize):
        raise ValueError(
            f"{what}: a Warp array of shape {shape} ({itemsize}-byte elements) has byte strides "
            f"{contiguous_strides(shape, itemsize)}, and Warp cannot index 2**31 bytes or more (its "
            "strides are int32): pass as_numpy=True, or fewer cameras per call")


def finish(a, shape: tuple[int, ...], as_numpy: bool, what: str = "result"):
    """A kernel output as a read-only numpy array (or a Warp array) of ``shape``; a Warp result
    whose strides Warp cannot hold is refused (``check_output``); numpy results are converted
    from ``a`` as it is, then reshaped by numpy."""
    if not as_numpy:
        check_output(shape, warp().types.type_size_in_bytes(a.dtype), what)
        return a if tuple(a.shape) == shape else a.reshape(shape)
    out = a.numpy().reshape(shape)
    out.setflags(write=False)
    return out
