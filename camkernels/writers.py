"""Writing render buffers to disk: arrays, 16-bit depth PNGs and 8-bit colour previews.

* ``write_npz(path, buffers, **extra)``: a ``PointBuffers`` (``depth``, ``index``) or
  ``MeshBuffers`` (``depth``, ``face``, ``bary``) plus named extra arrays, read back exactly by
  ``np.load``.
* ``write_depth_png(path, depth, depth_scale)`` / ``read_depth_png(path, depth_scale)``: 16-bit
  depth PNGs in BOP's convention, ``depth = value * depth_scale``, 0 for empty.
* ``write_depth_tiff(path, depth)`` / ``read_depth_tiff(path)``: float32 depth, bit for bit.
* ``write_mask_png(path, mask)``: a bool mask as an 8-bit PNG (255 inside); ``write_json``.
* ``preview_depth`` / ``preview_normals`` / ``preview_ids``: (H, W, 3) uint8 RGB previews (empty
  pixels black), written as PNG when a path is given.
* ``contact_sheet(images, path, columns)``: labelled tiles of previews on one sheet.

Inputs follow ``camkernels.results``: depth float32 ``+inf`` where empty, index / face int64 ``-1``
where empty. Images are one camera's (H, W) buffers: slice a batch (``buf.depth[m]``) or a
k-buffer (``buf.depth[..., j]``) first. Bad input raises ValueError naming the argument, before
anything is written; the output folder must exist (FileNotFoundError). Every file is written to a
temporary file in its folder and renamed into place, so a failed write leaves no partial file.
"""

from __future__ import annotations

import math
import os
import secrets
import warnings
import zipfile
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from .results import MeshBuffers, PointBuffers

__all__ = [
    "write_npz", "write_depth_png", "read_depth_png", "write_mask_png", "write_json", "write_depth_tiff", "read_depth_tiff",
    "preview_depth", "preview_normals", "preview_ids", "contact_sheet",
]

#: uint16 values a depth PNG can hold for a non-empty pixel (0 means empty).
DEPTH_PNG_MAX = 65535

#: The depth preview's colormap (viridis sampled at 11 evenly spaced stops), interpolated
#: linearly per channel; 0 is far (dark), 1 near (bright).
DEPTH_COLORMAP = np.array([
    [68, 1, 84], [72, 36, 117], [65, 68, 135], [53, 95, 141], [42, 120, 142], [33, 145, 140],
    [34, 168, 132], [68, 191, 112], [122, 209, 81], [189, 223, 38], [253, 231, 37],
], dtype=np.float64)

#: Height in pixels of the label strip under each tile of a contact sheet.
LABEL_HEIGHT = 16


# === helpers ======================================================================================
def _numpy(x: Any) -> np.ndarray:
    """A numpy view of x (Warp arrays and tensors through their ``.numpy()``)."""
    if not isinstance(x, np.ndarray) and hasattr(x, "numpy"):
        x = x.numpy()
    return np.asarray(x)


def _image2d(x: Any, name: str, kinds: str, what: str) -> np.ndarray:
    a = _numpy(x)
    if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"{name}: expected a non-empty (H, W) array, got shape {a.shape}")
    if a.dtype.kind not in kinds:
        raise ValueError(f"{name}: expected {what}, got dtype {a.dtype}")
    return a


def _write_atomic(path: Any, write: Callable[[Any], None]) -> None:
    """Call ``write(file)`` on a temporary file next to ``path`` and rename it to ``path``; on any
    error the temporary file is removed and ``path`` is left as it was."""
    path = Path(os.fspath(path))
    folder = path.parent
    if not folder.is_dir():
        raise FileNotFoundError(f"output folder does not exist: {str(folder)!r} (for {str(path)!r})")
    tmp = folder / f".{path.name}.{secrets.token_hex(6)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _save_png(path: Any, array: np.ndarray) -> None:
    from PIL import Image

    image = Image.fromarray(np.ascontiguousarray(array))
    _write_atomic(path, lambda f: image.save(f, format="PNG"))


def _checked_path(path: Any, name: str = "path") -> Any:
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"{name}: expected a str or os.PathLike, got {type(path).__name__}")
    return path


# === npz ==========================================================================================
_NPZ_FIELDS = {PointBuffers: (("depth", np.float32), ("index", np.int64)),
               MeshBuffers: (("depth", np.float32), ("face", np.int64), ("bary", np.float32))}


def write_npz(path: Any, buffers: PointBuffers | MeshBuffers, **extra: Any) -> None:
    """Write a ``PointBuffers`` (``depth`` float32, ``index`` int64) or ``MeshBuffers``
    (``depth`` float32, ``face`` int64, ``bary`` float32) and named extra arrays (e.g.
    ``instance=`` int32, ``normals=`` float32; kept in their dtype) to a compressed ``.npz`` at
    exactly ``path`` (no suffix added). Any shape (batches, k-buffers, the line camera); buffer
    arrays of other dtypes are converted only where lossless. ``np.load(path)`` gives them back
    bit for bit."""
    _checked_path(path)
    fields = _NPZ_FIELDS.get(type(buffers))
    if fields is None:
        raise ValueError(f"buffers: expected PointBuffers or MeshBuffers, got {type(buffers).__name__}")
    arrays: dict[str, np.ndarray] = {}
    for name, dtype in fields:
        a = _numpy(getattr(buffers, name))
        if not np.can_cast(a.dtype, dtype, "safe"):
            raise ValueError(f"buffers.{name}: expected {np.dtype(dtype).name}, got dtype {a.dtype}")
        arrays[name] = a.astype(dtype, copy=False)
    shape = arrays["depth"].shape
    id_name = fields[1][0]
    if arrays[id_name].shape != shape:
        raise ValueError(f"buffers.{id_name}: shape {arrays[id_name].shape} differs from "
                         f"buffers.depth's {shape}")
    if "bary" in arrays:
        b = arrays["bary"].shape
        if b[:-1] != shape or b[-1:] not in ((2,), (3,)):
            raise ValueError(f"buffers.bary: expected shape {shape + (3,)} (line camera: "
                             f"{shape + (2,)}), got {b}")
    for name, value in extra.items():
        if name in arrays:
            raise ValueError(f"{name}: the name of a buffer field; give the extra array another name")
        a = _numpy(value)
        if a.dtype.kind not in "biufcUS":
            raise ValueError(f"{name}: expected a numeric, bool or string array, got dtype {a.dtype}")
        arrays[name] = a

    def write(f: Any) -> None:  # np.savez_compressed's layout, without its keyword names
        with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, a in arrays.items():
                with zf.open(name + ".npy", "w", force_zip64=True) as g:
                    np.lib.format.write_array(g, a, allow_pickle=False)

    _write_atomic(path, write)


# === depth PNG ====================================================================================
def write_depth_tiff(path: Any, depth: Any) -> None:
    """An (H, W) depth as a float32 TIFF, bit for bit (+inf where empty)."""
    d = np.asarray(_numpy(depth))
    if d.ndim != 2 or d.dtype.kind != "f":
        raise ValueError(f"depth must be an (H, W) float array, got {d.dtype} {d.shape}")
    from PIL import Image

    image = Image.fromarray(np.ascontiguousarray(d, dtype=np.float32), mode="F")
    _write_atomic(_checked_path(path), lambda f: image.save(f, format="TIFF"))


def read_depth_tiff(path: Any) -> np.ndarray:
    """The float32 depth of ``write_depth_tiff``; ValueError for a TIFF that is not one channel
    of float32."""
    from PIL import Image

    with Image.open(_checked_path(path)) as im:
        if im.mode != "F":
            raise ValueError(f"{path}: not a float32 depth TIFF (mode {im.mode!r})")
        return np.array(im, dtype=np.float32)


def write_json(path: Any, doc: Any) -> None:
    """A JSON document (indented), written atomically."""
    import json

    text = json.dumps(doc, indent=2).encode()
    _write_atomic(_checked_path(path), lambda f: f.write(text))


def write_mask_png(path: Any, mask: Any) -> None:
    """An (H, W) boolean mask as an 8-bit PNG, 255 inside, 0 outside (BOP's masks)."""
    m = np.asarray(mask)
    if m.ndim != 2 or m.dtype != np.bool_:
        raise ValueError(f"mask must be an (H, W) bool array, got {m.dtype} {m.shape}")
    _save_png(_checked_path(path), (m * np.uint8(255)).astype(np.uint8))


def _depth_scale(depth_scale: Any) -> float:
    try:
        s = float(depth_scale)
    except (TypeError, ValueError):
        raise ValueError(f"depth_scale: expected a positive number, got {depth_scale!r}") from None
    if not (math.isfinite(s) and s > 0):
        raise ValueError(f"depth_scale: expected a positive finite number, got {depth_scale!r}")
    return s


def write_depth_png(path: Any, depth: Any, depth_scale: float = 1.0) -> int:
    """Write an (H, W) depth image as a 16-bit grayscale PNG in BOP's convention
    ``depth = value * depth_scale``: the stored value is ``round(depth / depth_scale)`` (half to
    even), depth in the caller's units (BOP: millimetres; from metres pass ``depth * 1000``), and
    0 for empty (``+inf``) pixels.

    Pixels that cannot be stored (NaN, ``-inf``, negative, rounding to 0 or above 65535) are
    written as 0 (empty) and reported in one warning with their count, never clipped. Returns that
    count."""
    _checked_path(path)
    d = _image2d(depth, "depth", "f", "a floating-point depth image")
    scale = _depth_scale(depth_scale)
    empty = d == np.inf
    with np.errstate(invalid="ignore", over="ignore"):
        q = np.rint(d.astype(np.float64) / scale)
        ok = np.isfinite(q) & (q >= 1) & (q <= DEPTH_PNG_MAX)
    bad = int(np.count_nonzero(~ok & ~empty))
    out = np.zeros(d.shape, dtype=np.uint16)
    out[ok] = q[ok].astype(np.uint16)
    _save_png(path, out)
    if bad:
        warnings.warn(
            f"write_depth_png: {bad} pixel(s) of {str(path)!r} written as 0 (empty): their depth "
            f"is NaN, -inf, negative or rounds outside 1..{DEPTH_PNG_MAX} at depth_scale={scale:g}",
            RuntimeWarning, stacklevel=2)
    return bad


def read_depth_png(path: Any, depth_scale: float = 1.0) -> np.ndarray:
    """Read a 16-bit depth PNG as (H, W) float32 ``value * depth_scale``, ``+inf`` where the
    value is 0 (empty)."""
    from PIL import Image

    _checked_path(path)
    scale = _depth_scale(depth_scale)
    with Image.open(path) as image:
        if image.format != "PNG" or image.mode not in ("I;16", "I;16B", "I;16L", "I"):
            raise ValueError(f"path: {str(path)!r} is not a 16-bit grayscale PNG "
                             f"(format {image.format}, mode {image.mode})")
        value = np.asarray(image)
    value = value.astype(np.float64)
    depth = (value * scale).astype(np.float32)
    depth[value == 0] = np.inf
    return depth


# === previews =====================================================================================
def preview_depth(depth: Any, path: Any = None, vmin: float | None = None,
                  vmax: float | None = None) -> np.ndarray:
    """Colour-map an (H, W) depth image (``DEPTH_COLORMAP``, viridis-like): depth ``vmin`` (near,
    default the smallest finite depth) is bright yellow, ``vmax`` (far, default the largest) dark
    purple, values outside clamp; empty (non-finite) pixels are black. Returns (H, W, 3) uint8
    and writes an RGB PNG to ``path`` if given."""
    d = _image2d(depth, "depth", "fiu", "a numeric depth image").astype(np.float64)
    finite = np.isfinite(d)
    for name, v in (("vmin", vmin), ("vmax", vmax)):
        if v is not None and not (isinstance(v, (int, float, np.number)) and math.isfinite(v)):
            raise ValueError(f"{name}: expected a finite number or None, got {v!r}")
    if vmin is not None and vmax is not None and vmin > vmax:
        raise ValueError(f"vmin, vmax: vmin ({vmin}) is greater than vmax ({vmax})")
    lo = float(vmin) if vmin is not None else (float(d[finite].min()) if finite.any() else 0.0)
    hi = float(vmax) if vmax is not None else (float(d[finite].max()) if finite.any() else 1.0)
    hi = max(hi, lo)
    rgb = np.zeros(d.shape + (3,), dtype=np.uint8)
    if finite.any():
        t = np.ones(int(finite.sum())) if hi == lo else np.clip((hi - d[finite]) / (hi - lo), 0, 1)
        stops = np.linspace(0.0, 1.0, len(DEPTH_COLORMAP))
        rgb[finite] = np.stack([np.interp(t, stops, DEPTH_COLORMAP[:, c]) for c in range(3)],
                               axis=-1).round().astype(np.uint8)
    if path is not None:
        _save_png(_checked_path(path), rgb)
    return rgb


def preview_normals(normals: Any, path: Any = None) -> np.ndarray:
    """Map (H, W, 3) unit normals to colours ``round((n + 1) / 2 * 255)`` (components clamped to
    [-1, 1]); pixels with a non-finite component or a zero normal are empty, black. Returns
    (H, W, 3) uint8 and writes an RGB PNG to ``path`` if given."""
    n = _numpy(normals)
    if n.ndim != 3 or n.shape[2] != 3 or n.shape[0] == 0 or n.shape[1] == 0:
        raise ValueError(f"normals: expected a non-empty (H, W, 3) array, got shape {n.shape}")
    if n.dtype.kind not in "fiu":
        raise ValueError(f"normals: expected a numeric array, got dtype {n.dtype}")
    n = n.astype(np.float64)
    valid = np.isfinite(n).all(axis=-1) & (n != 0).any(axis=-1)
    rgb = np.zeros(n.shape, dtype=np.uint8)
    rgb[valid] = np.round((np.clip(n[valid], -1, 1) + 1) / 2 * 255).astype(np.uint8)
    if path is not None:
        _save_png(_checked_path(path), rgb)
    return rgb


def _id_colors(ids: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 colours of non-negative ids: splitmix64 of the id, three bytes mapped to
    32..255 (never black)."""
    z = ids.astype(np.uint64) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    channels = [(z >> np.uint64(s)) & np.uint64(0xFF) for s in (0, 8, 16)]
    return np.stack([32 + (c * np.uint64(224) >> np.uint64(8)) for c in channels],
                    axis=-1).astype(np.uint8)


def preview_ids(ids: Any, path: Any = None) -> np.ndarray:
    """Colour an (H, W) integer id image (face, point or instance ids): each id >= 0 gets a
    deterministic colour hashed from its value (the same on every call and machine, never
    black), ``-1`` (empty) is black. Returns (H, W, 3) uint8 and writes an RGB PNG to ``path``
    if given."""
    a = _image2d(ids, "ids", "iu", "an integer id image")
    if a.dtype.kind == "i" and (a < -1).any():
        raise ValueError(f"ids: expected ids >= 0 or -1 (empty), got {int(a.min())}")
    valid = a >= 0
    rgb = np.zeros(a.shape + (3,), dtype=np.uint8)
    rgb[valid] = _id_colors(a[valid])
    if path is not None:
        _save_png(_checked_path(path), rgb)
    return rgb


# === contact sheet ================================================================================
def _label_font() -> Any:
    from PIL import ImageFont

    # the bitmap font, the same on every install (load_default prefers FreeType when present)
    if hasattr(ImageFont, "load_default_imagefont"):
        return ImageFont.load_default_imagefont()
    return ImageFont.load_default()


def contact_sheet(images: Mapping[str, Any], path: Any = None,
                  columns: int | None = None) -> np.ndarray:
    """Tile (H, W, 3) uint8 images, in the mapping's order, row-major on a grid of ``columns``
    (default ``ceil(sqrt(n))``) cells, each as large as the largest image (smaller ones at the top
    left, black around) plus a ``LABEL_HEIGHT`` strip under it with the label in Pillow's default
    bitmap font (cut to fit). The sheet is ``(rows * (H + LABEL_HEIGHT), columns * W, 3)`` uint8;
    returned and written as an RGB PNG to ``path`` if given."""
    from PIL import Image, ImageDraw

    if not isinstance(images, Mapping) or len(images) == 0:
        raise ValueError("images: expected a non-empty mapping of labels to (H, W, 3) uint8 images")
    tiles = []
    for label, img in images.items():
        a = _numpy(img)
        if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] == 0 or a.shape[1] == 0:
            raise ValueError(f"images[{label!r}]: expected a non-empty (H, W, 3) array, got shape {a.shape}")
        if a.dtype != np.uint8:
            raise ValueError(f"images[{label!r}]: expected dtype uint8, got {a.dtype}")
        tiles.append((str(label), a))
    n = len(tiles)
    if columns is None:
        columns = math.ceil(math.sqrt(n))
    elif isinstance(columns, bool) or not isinstance(columns, (int, np.integer)) or columns < 1:
        raise ValueError(f"columns: expected a positive int or None, got {columns!r}")
    columns = min(int(columns), n)
    rows = math.ceil(n / columns)
    th = max(a.shape[0] for _, a in tiles)
    tw = max(a.shape[1] for _, a in tiles)
    ch = th + LABEL_HEIGHT
    sheet = np.zeros((rows * ch, columns * tw, 3), dtype=np.uint8)
    for i, (_, a) in enumerate(tiles):
        r, c = divmod(i, columns)
        sheet[r * ch:r * ch + a.shape[0], c * tw:c * tw + a.shape[1]] = a
        sheet[r * ch + th:(r + 1) * ch, c * tw:(c + 1) * tw] = 40  # label strip
    canvas = Image.fromarray(sheet)
    draw = ImageDraw.Draw(canvas)
    font = _label_font()
    for i, (label, _) in enumerate(tiles):
        r, c = divmod(i, columns)
        text = label
        while text and draw.textlength(text, font=font) > tw - 4:
            text = text[:-1]
        top = font.getbbox("Ag")[1]
        draw.text((c * tw + 2, r * ch + th + 2 - top), text, fill=(255, 255, 255), font=font)
    sheet = np.asarray(canvas).copy()
    if path is not None:
        _save_png(_checked_path(path), sheet)
    return sheet
