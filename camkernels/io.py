"""Camera files: camkernels' own JSON, COLMAP sparse models, OpenCV calibration files and
nerfstudio / instant-ngp ``transforms.json``.

* **JSON** (``write_camera_json`` / ``read_camera_json``): one camera as ``Camera.to_dict()``
  (``{"model": <class name>, <constructor argument>: ...}``), or an object of named cameras.
  Every registered class; exact (bit-identical projections after a round trip).
* **COLMAP** (``read_colmap`` / ``write_colmap``): ``cameras``, ``images``, ``points3D`` as
  ``.txt`` or ``.bin`` (COLMAP 4's ``rigs`` / ``frames`` are not read: images carry their composed
  pose). An image's ``QW QX QY QZ TX TY TZ`` is world to camera, our ``(R, t)``; COLMAP puts pixel
  centres at half-integers as camkernels does, so cx, cy carry over unchanged.
* **OpenCV** (``read_opencv_calibration`` / ``write_opencv_calibration``): ``cv2.FileStorage``
  YAML (``%YAML:1.0`` and ``%YAML 1.2``), JSON and XML. OpenCV puts pixel centres at integers: its
  cx, cy are ours minus 0.5 (``OpenCVCamera.from_opencv`` / ``FisheyeCamera.from_opencv``).
* **transforms.json** (``read_transforms`` / ``write_transforms``): nerfstudio's fields;
  ``transform_matrix`` is camera to world in OpenGL camera axes (x right, y up, z backward), ours
  are x right, y down, z forward: ``R = (M[:3, :3] diag(1, -1, -1))^T``, ``t = -R M[:3, 3]``;
  cx, cy as COLMAP's.

Malformed files raise ValueError naming the file and the line, key or byte offset; nothing
half-read is returned, and writers check everything before they write.
"""

from __future__ import annotations

import json
import math
import re
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import colmap as _colmap
from .cameras.base import Camera
from .cameras.equirectangular import Equirectangular
from .cameras.fisheye import FisheyeCamera
from .cameras.opencv import OpenCVCamera
from .cameras.pinhole import Pinhole

__all__ = [
    "write_camera_json", "read_camera_json",
    "Reconstruction", "read_colmap", "write_colmap",
    "read_opencv_calibration", "write_opencv_calibration",
    "read_transforms", "write_transforms",
]


# === camkernels JSON ==============================================================================
def write_camera_json(path: Any, cameras: Camera | Mapping[str, Camera]) -> None:
    """Write one camera (``camera.to_dict()``) or a mapping of names to cameras (an object of
    their dicts) as JSON."""
    if isinstance(cameras, Camera):
        obj: Any = cameras.to_dict()
    elif isinstance(cameras, Mapping):
        obj = {}
        for k, cam in cameras.items():
            if not isinstance(k, str) or not isinstance(cam, Camera):
                raise TypeError(f"cameras: expected a mapping of str to Camera, got {k!r}: {type(cam).__name__}")
            obj[k] = cam.to_dict()
    else:
        raise TypeError(f"cameras must be a Camera or a mapping of names to cameras, got {type(cameras).__name__}")
    Path(path).write_text(json.dumps(obj, indent=1, allow_nan=False) + "\n")


def read_camera_json(path: Any) -> Camera | dict[str, Camera]:
    """The camera of a ``write_camera_json`` file (an object with a string ``"model"``), or its
    dict of named cameras (any other object). ValueError naming the file and key otherwise."""
    obj = _load_json(path)
    if isinstance(obj, dict) and isinstance(obj.get("model"), str):
        return Camera.from_dict(obj, where=str(path))
    if not isinstance(obj, dict):
        raise ValueError(f"{path}: expected a camera object or an object of named cameras, got {type(obj).__name__}")
    return {k: Camera.from_dict(v, where=f"{path}: key {k!r}") for k, v in obj.items()}


def _load_json(path: Any, text: str | None = None) -> Any:
    text = Path(path).read_text() if text is None else text
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: line {e.lineno} column {e.colno}: not JSON ({e.msg})") from None


# === COLMAP =======================================================================================
@dataclass(frozen=True, eq=False)
class Reconstruction:
    """A COLMAP sparse model: the registered images' posed cameras and the 3D points. Not kept:
    2D keypoints, tracks and reprojection errors (``write_colmap`` writes images without keypoints
    and points with empty tracks), and depth kinds (COLMAP has none: ``from_colmap`` picks
    "range" where a camera sees beyond 90 degrees, else "z")."""

    #: Image name -> its camera at its pose (``from_colmap`` of its COLMAP camera).
    cameras: dict[str, Camera]
    #: COLMAP camera id -> the camera at the identity pose.
    intrinsics: dict[int, Camera]
    #: (N, 3) float64 point positions, (N, 3) uint8 colours, (N,) int64 COLMAP point ids.
    points: np.ndarray
    colors: np.ndarray
    point_ids: np.ndarray
    #: Image name -> (width, height) of its camera.
    sizes: dict[str, tuple[int, int]]
    #: Image name -> COLMAP image id; image name -> COLMAP camera id.
    image_ids: dict[str, int]
    camera_ids: dict[str, int]
    #: COLMAP camera id -> (width, height).
    camera_sizes: dict[int, tuple[int, int]]
    #: Image name -> (QW, QX, QY, QZ) as read: ``write_colmap`` writes it again where the camera's
    #: R is still its rotation, so a read / write / read round trip is exact.
    quaternions: dict[str, np.ndarray]

    @classmethod
    def from_cameras(cls, cameras: Mapping[str, Camera], sizes: Mapping[str, Any] | tuple[int, int],
                     points: Any = None, colors: Any = None) -> "Reconstruction":
        """A reconstruction of posed cameras (image name -> camera; ``to_colmap`` must represent
        each) with image sizes (name -> (width, height), or one size for all), one COLMAP camera
        per distinct (model, params, size), ids from 1 in order, and optional points (N, 3) with
        colours (N, 3) uint8 (default 0)."""
        names = list(cameras)
        size_of = _size_lookup(sizes, names)
        intr: dict[int, Camera] = {}
        cam_sizes: dict[int, tuple[int, int]] = {}
        cam_ids: dict[str, int] = {}
        seen: dict[tuple, int] = {}
        for name in names:
            cam = cameras[name]
            model, params = _colmap.to_colmap(cam)
            key = (model, tuple(params), size_of[name], getattr(cam, "depth", None))
            if key not in seen:
                cid = seen[key] = len(seen) + 1
                intr[cid] = _colmap.from_colmap(model, *size_of[name], params, depth=getattr(cam, "depth", None))
                cam_sizes[cid] = size_of[name]
            cam_ids[name] = seen[key]
        pts = np.zeros((0, 3)) if points is None else np.array(points, dtype=np.float64).reshape(-1, 3)
        col = np.zeros((len(pts), 3), np.uint8) if colors is None else np.array(colors, dtype=np.uint8).reshape(-1, 3)
        if len(col) != len(pts):
            raise ValueError(f"colors: {len(col)} colours for {len(pts)} points")
        return cls(cameras=dict(cameras), intrinsics=intr, points=pts, colors=col,
                   point_ids=np.arange(1, len(pts) + 1, dtype=np.int64), sizes=dict(size_of),
                   image_ids={n: i + 1 for i, n in enumerate(names)}, camera_ids=cam_ids,
                   camera_sizes=cam_sizes, quaternions={})


_COLMAP_FILES = ("cameras", "images", "points3D")
_COLMAP_ALL = ("cameras", "images", "points3D", "rigs", "frames")


def read_colmap(path: Any) -> Reconstruction:
    """Read the COLMAP sparse model in folder ``path``: ``cameras``, ``images`` and ``points3D``,
    all ``.bin`` (preferred) or all ``.txt``. FileNotFoundError when neither set is complete;
    ValueError naming the file and line (text) or byte offset (binary) for a malformed file, an
    unknown camera model or an image of an unknown camera."""
    folder = Path(path)
    for ext in (".bin", ".txt"):
        files = [folder / (n + ext) for n in _COLMAP_FILES]
        if all(f.is_file() for f in files):
            break
    else:
        raise FileNotFoundError(f"{folder}: no COLMAP model (needs cameras, images and points3D, all .bin or all .txt)")
    if ext == ".bin":
        cams = _read_cameras_bin(files[0])
        imgs = _read_images_bin(files[1])
        pts = _read_points_bin(files[2])
    else:
        cams = _read_cameras_txt(files[0])
        imgs = _read_images_txt(files[1])
        pts = _read_points_txt(files[2])
    intrinsics, camera_sizes, models = {}, {}, {}
    for cid, (model, w, h, params, where) in cams.items():
        try:
            intrinsics[cid] = _colmap.from_colmap(model, w, h, params)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{where}: camera {cid}: {e}") from None
        camera_sizes[cid] = (w, h)
        models[cid] = (model, params)
    cameras, sizes, image_ids, camera_ids, quats = {}, {}, {}, {}, {}
    for iid, (q, t, cid, name, where) in imgs.items():
        if cid not in models:
            raise ValueError(f"{where}: image {iid} ({name}) has camera id {cid}, which is not in the cameras file")
        if name in cameras:
            raise ValueError(f"{where}: image name {name!r} appears twice")
        try:
            R = _R_from_quaternion(q)
            model, params = models[cid]
            cameras[name] = _colmap.from_colmap(model, *camera_sizes[cid], params, R=R, t=t,
                                                depth=getattr(intrinsics[cid], "depth", None))
        except (TypeError, ValueError) as e:
            raise ValueError(f"{where}: image {iid} ({name}): {e}") from None
        sizes[name] = camera_sizes[cid]
        image_ids[name] = iid
        camera_ids[name] = cid
        q = np.array(q, dtype=np.float64)
        q.setflags(write=False)
        quats[name] = q
    ids, xyz, rgb = pts
    return Reconstruction(cameras=cameras, intrinsics=intrinsics, points=xyz, colors=rgb, point_ids=ids,
                          sizes=sizes, image_ids=image_ids, camera_ids=camera_ids,
                          camera_sizes=camera_sizes, quaternions=quats)


def write_colmap(path: Any, reconstruction: Reconstruction, *, binary: bool = False,
                 overwrite: bool = False) -> None:
    """Write ``reconstruction`` as a COLMAP sparse model (``cameras``, ``images``, ``points3D``,
    ``.bin`` with ``binary`` else ``.txt``) into folder ``path`` (created). COLMAP readers build
    one trivial rig and frame per camera and image. FileExistsError where the folder holds a model
    file (of either format, rigs and frames included) unless ``overwrite``, which removes them.
    ValueError, before anything is written, for a camera COLMAP cannot represent
    (``colmap.to_colmap``) or an image's camera whose intrinsics differ from its camera id's."""
    rec = reconstruction
    cams = []
    for cid in sorted(rec.intrinsics):
        if cid not in rec.camera_sizes:
            raise ValueError(f"camera {cid} has no size in camera_sizes")
        model, params = _colmap.to_colmap(rec.intrinsics[cid])
        cams.append((cid, _colmap.MODELS[model], rec.camera_sizes[cid], params))
    imgs = []
    for name, cam in rec.cameras.items():
        if not name or any(c.isspace() for c in name):
            raise ValueError(f"image name {name!r}: COLMAP names are non-empty and hold no whitespace")
        cid = rec.camera_ids.get(name)
        if name not in rec.image_ids:
            raise ValueError(f"image {name!r} has no id in image_ids")
        if cid not in rec.intrinsics:
            raise ValueError(f"image {name!r}: camera id {cid} is not in intrinsics")
        if _colmap.to_colmap(cam) != _colmap.to_colmap(rec.intrinsics[cid]):
            raise ValueError(f"image {name!r}: its camera's intrinsics differ from intrinsics[{cid}]")
        q = rec.quaternions.get(name)
        if q is None or not np.array_equal(_R_from_quaternion(q), cam.R):
            q = _quaternion_from_R(cam.R)
        imgs.append((rec.image_ids[name], [float(x) for x in q], [float(x) for x in cam.t], cid, name))
    imgs.sort()
    if len({i[0] for i in imgs}) != len(imgs):
        raise ValueError("image_ids: two images share an id")
    pts = (np.asarray(rec.point_ids, np.int64).reshape(-1), np.asarray(rec.points, np.float64).reshape(-1, 3),
           np.asarray(rec.colors, np.uint8).reshape(-1, 3))
    if not len(pts[0]) == len(pts[1]) == len(pts[2]):
        raise ValueError(f"points, colors and point_ids differ in length ({len(pts[1])}, {len(pts[2])}, {len(pts[0])})")
    if binary:
        blobs = {"cameras.bin": _cameras_bin(cams), "images.bin": _images_bin(imgs), "points3D.bin": _points_bin(pts)}
    else:
        blobs = {"cameras.txt": _cameras_txt(cams).encode(), "images.txt": _images_txt(imgs).encode(),
                 "points3D.txt": _points_txt(pts).encode()}
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    present = [folder / (n + e) for n in _COLMAP_ALL for e in (".bin", ".txt") if (folder / (n + e)).exists()]
    if present and not overwrite:
        raise FileExistsError(f"{folder}: holds a COLMAP model ({', '.join(p.name for p in present)}); "
                              "pass overwrite=True to replace it")
    for p in present:
        p.unlink()
    for n, b in blobs.items():
        (folder / n).write_bytes(b)


def _R_from_quaternion(q: Any) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (n > 0 and math.isfinite(n)):
        raise ValueError(f"quaternion {list(q)} has no rotation")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _quaternion_from_R(R: np.ndarray) -> np.ndarray:
    """(w, x, y, z), w >= 0, of a rotation matrix (Shepperd: from its largest diagonal term)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    i = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if i == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif i == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif i == 2:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return -q if q[0] < 0 else q


# --- text ---------------------------------------------------------------------------------------
def _text_lines(path: Path):
    """(line number, tokens) of a COLMAP text file's lines, comments dropped (blank lines kept:
    an image's second line may be empty)."""
    try:
        text = path.read_text()
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not a text file ({e})") from None
    for no, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s.startswith("#"):
            yield no, s.split()


def _num(tok: str, kind: type, where: str, what: str):
    try:
        v = int(tok) if kind is int else float(tok)
    except ValueError:
        kind_name = "an integer" if kind is int else "a number"
        raise ValueError(f"{where}: {what} must be {kind_name}, got {tok!r}") from None
    if kind is float and not math.isfinite(v):
        raise ValueError(f"{where}: {what} must be finite, got {tok!r}")
    return v


def _read_cameras_txt(path: Path) -> dict:
    out = {}
    for no, tok in _text_lines(path):
        if not tok:
            continue
        where = f"{path}: line {no}"
        if len(tok) < 4:
            raise ValueError(f"{where}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS..., got {' '.join(tok)!r}")
        cid = _num(tok[0], int, where, "CAMERA_ID")
        model = _model_of(tok[1], where)
        w = _num(tok[2], int, where, "WIDTH")
        h = _num(tok[3], int, where, "HEIGHT")
        params = [_num(x, float, where, f"parameter {k + 1}") for k, x in enumerate(tok[4:])]
        if len(params) != len(model.params):
            raise ValueError(f"{where}: {model.name} has {len(model.params)} parameters ({', '.join(model.params)}), "
                             f"got {len(params)}")
        if cid in out:
            raise ValueError(f"{where}: camera id {cid} appears twice")
        out[cid] = (model.name, w, h, params, where)
    return out


def _model_of(name: Any, where: str):
    try:
        return _colmap.colmap_model(name)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None


def _read_images_txt(path: Path) -> dict:
    out = {}
    lines = iter(_text_lines(path))
    for no, tok in lines:
        if not tok:
            continue
        where = f"{path}: line {no}"
        if len(tok) != 10:
            raise ValueError(f"{where}: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, got {len(tok)} fields")
        iid = _num(tok[0], int, where, "IMAGE_ID")
        q = [_num(x, float, where, n) for x, n in zip(tok[1:5], ("QW", "QX", "QY", "QZ"))]
        t = [_num(x, float, where, n) for x, n in zip(tok[5:8], ("TX", "TY", "TZ"))]
        cid = _num(tok[8], int, where, "CAMERA_ID")
        no2, tok2 = next(lines, (no + 1, []))
        w2 = f"{path}: line {no2}"
        if len(tok2) % 3:
            raise ValueError(f"{w2}: expected (X, Y, POINT3D_ID) triples of image {iid}, got {len(tok2)} values")
        for k in range(0, len(tok2), 3):
            _num(tok2[k], float, w2, "X")
            _num(tok2[k + 1], float, w2, "Y")
            _num(tok2[k + 2], int, w2, "POINT3D_ID")
        if iid in out:
            raise ValueError(f"{where}: image id {iid} appears twice")
        out[iid] = (q, t, cid, tok[9], where)
    return out


def _read_points_txt(path: Path):
    ids, xyz, rgb = [], [], []
    for no, tok in _text_lines(path):
        if not tok:
            continue
        where = f"{path}: line {no}"
        if len(tok) < 8 or (len(tok) - 8) % 2:
            raise ValueError(f"{where}: expected POINT3D_ID X Y Z R G B ERROR (IMAGE_ID POINT2D_IDX)..., "
                             f"got {len(tok)} fields")
        ids.append(_num(tok[0], int, where, "POINT3D_ID"))
        xyz.append([_num(x, float, where, n) for x, n in zip(tok[1:4], "XYZ")])
        c = [_num(x, int, where, n) for x, n in zip(tok[4:7], "RGB")]
        if not all(0 <= v <= 255 for v in c):
            raise ValueError(f"{where}: colour {c} outside 0..255")
        rgb.append(c)
        _num(tok[7], float, where, "ERROR")
        for k in range(8, len(tok)):
            _num(tok[k], int, where, "track entry")
    return _points_arrays(ids, xyz, rgb, path)


def _points_arrays(ids, xyz, rgb, path):
    ids = np.array(ids, dtype=np.int64).reshape(-1)
    if len(np.unique(ids)) != len(ids):
        raise ValueError(f"{path}: a point id appears twice")
    return ids, np.array(xyz, dtype=np.float64).reshape(-1, 3), np.array(rgb, dtype=np.uint8).reshape(-1, 3)


def _fmt(x: float) -> str:
    return repr(float(x))


def _cameras_txt(cams) -> str:
    out = ["# Camera list with one line of data per camera:",
           "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]", f"# Number of cameras: {len(cams)}"]
    for cid, m, (w, h), params in cams:
        out.append(" ".join([str(cid), m.name, str(w), str(h), *map(_fmt, params)]))
    return "\n".join(out) + "\n"


def _images_txt(imgs) -> str:
    out = ["# Image list with two lines of data per image:",
           "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME",
           "#   POINTS2D[] as (X, Y, POINT3D_ID)", f"# Number of images: {len(imgs)}"]
    for iid, q, t, cid, name in imgs:
        out += [" ".join([str(iid), *map(_fmt, q), *map(_fmt, t), str(cid), name]), ""]
    return "\n".join(out) + "\n"


def _points_txt(pts) -> str:
    ids, xyz, rgb = pts
    out = ["# 3D point list with one line of data per point:",
           "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)",
           f"# Number of points: {len(ids)}"]
    for i, p, c in zip(ids, xyz, rgb):
        out.append(" ".join([str(int(i)), *map(_fmt, p), *map(str, map(int, c)), "-1"]))
    return "\n".join(out) + "\n"


# --- binary -------------------------------------------------------------------------------------
class _Bin:
    """A cursor over a binary COLMAP file whose errors name the file, record and byte offset."""

    def __init__(self, path: Path):
        self.path, self.data, self.pos = path, path.read_bytes(), 0

    def take(self, fmt: str, what: str):
        size = struct.calcsize("<" + fmt)
        if self.pos + size > len(self.data):
            raise ValueError(f"{self.path}: truncated at byte {self.pos} reading {what} "
                             f"({len(self.data)} bytes in the file)")
        v = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += size
        return v

    def skip(self, n: int, what: str) -> None:
        if self.pos + n > len(self.data):
            raise ValueError(f"{self.path}: truncated at byte {self.pos} reading {what} "
                             f"({len(self.data)} bytes in the file)")
        self.pos += n

    def count(self, what: str) -> int:
        n = self.take("Q", f"the number of {what}")[0]
        if n > len(self.data):
            raise ValueError(f"{self.path}: byte 0: implausible number of {what} ({n})")
        return n

    def end(self) -> None:
        if self.pos != len(self.data):
            raise ValueError(f"{self.path}: {len(self.data) - self.pos} unexpected bytes after the last record "
                             f"(from byte {self.pos})")


def _finite(vals, where: str, what: str):
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{where}: {what} must be finite, got {list(vals)}")
    return list(vals)


def _read_cameras_bin(path: Path) -> dict:
    f, out = _Bin(path), {}
    for k in range(f.count("cameras")):
        at = f.pos
        where = f"{path}: camera record {k} (byte {at})"
        cid, mid, w, h = f.take("IiQQ", f"camera record {k}")
        try:
            m = _colmap.colmap_model(mid)
        except ValueError:
            raise ValueError(f"{where}: unknown camera model id {mid}") from None
        params = _finite(f.take(f"{len(m.params)}d", f"the parameters of camera record {k}"), where, "params")
        if cid in out:
            raise ValueError(f"{where}: camera id {cid} appears twice")
        out[cid] = (m.name, w, h, params, where)
    f.end()
    return out


def _read_images_bin(path: Path) -> dict:
    f, out = _Bin(path), {}
    for k in range(f.count("images")):
        where = f"{path}: image record {k} (byte {f.pos})"
        iid, qw, qx, qy, qz, tx, ty, tz, cid = f.take("I7dI", f"image record {k}")
        end = f.data.find(b"\0", f.pos)
        if end < 0:
            raise ValueError(f"{path}: truncated at byte {f.pos} reading the name of image record {k}")
        try:
            name = f.data[f.pos:end].decode()
        except UnicodeDecodeError:
            raise ValueError(f"{where}: image name is not UTF-8") from None
        f.pos = end + 1
        n2 = f.take("Q", f"the number of 2D points of image record {k}")[0]
        f.skip(24 * n2, f"the 2D points of image record {k}")
        if iid in out:
            raise ValueError(f"{where}: image id {iid} appears twice")
        out[iid] = (_finite((qw, qx, qy, qz), where, "quaternion"), _finite((tx, ty, tz), where, "translation"),
                    cid, name, where)
    f.end()
    return out


def _read_points_bin(path: Path):
    f = _Bin(path)
    n = f.count("points")
    ids, xyz, rgb = np.zeros(n, np.int64), np.zeros((n, 3)), np.zeros((n, 3), np.uint8)
    for k in range(n):
        at = f.pos
        pid, x, y, z, r, g, b, _err, tl = f.take("Q3d3BdQ", f"point record {k}")
        if pid >= 2 ** 63:
            raise ValueError(f"{path}: point record {k} (byte {at}): point id {pid} out of range")
        ids[k], xyz[k], rgb[k] = pid, _finite((x, y, z), f"{path}: point record {k} (byte {at})", "position"), (r, g, b)
        f.skip(8 * tl, f"the track of point record {k}")
    f.end()
    return _points_arrays(ids, xyz, rgb, path)


def _cameras_bin(cams) -> bytes:
    out = [struct.pack("<Q", len(cams))]
    for cid, m, (w, h), params in cams:
        out.append(struct.pack(f"<IiQQ{len(params)}d", cid, m.id, w, h, *params))
    return b"".join(out)


def _images_bin(imgs) -> bytes:
    out = [struct.pack("<Q", len(imgs))]
    for iid, q, t, cid, name in imgs:
        out.append(struct.pack("<I7dI", iid, *q, *t, cid) + name.encode() + b"\0" + struct.pack("<Q", 0))
    return b"".join(out)


def _points_bin(pts) -> bytes:
    ids, xyz, rgb = pts
    out = [struct.pack("<Q", len(ids))]
    for i, p, c in zip(ids, xyz, rgb):
        out.append(struct.pack("<Q3d3BdQ", int(i), *map(float, p), *map(int, c), -1.0, 0))
    return b"".join(out)


# === OpenCV calibration files =====================================================================
#: Accepted spellings of the calibration keys (matched case-insensitively).
_K_KEYS = ("camera_matrix", "K", "cameraMatrix", "intrinsic_matrix")
_D_KEYS = ("distortion_coefficients", "D", "dist_coeffs", "distCoeffs", "distortion_coeffs")
_W_KEYS = ("image_width", "width")
_H_KEYS = ("image_height", "height")
_FISHEYE_MODELS = ("fisheye", "equidistant", "kannala_brandt")
_PLAIN_MODELS = ("plumb_bob", "rational_polynomial", "radtan", "opencv")


def read_opencv_calibration(path: Any) -> tuple[Camera, tuple[int, int]]:
    """``(camera, (width, height))`` of an OpenCV calibration file: ``cv2.FileStorage`` YAML
    (``%YAML:1.0`` or ``%YAML 1.2``; ``!!opencv-matrix`` rows/cols/dt/data and
    ``!!opencv-nd-matrix`` sizes/dt/data, or untagged rows/cols/data maps as ROS writes), JSON
    (``type_id`` matrices) or XML, parsed here (no cv2 or PyYAML needed).

    Keys, matched case-insensitively: the camera matrix ``camera_matrix`` / ``K`` /
    ``cameraMatrix`` / ``intrinsic_matrix``; the distortion ``distortion_coefficients`` / ``D`` /
    ``dist_coeffs`` / ``distCoeffs`` / ``distortion_coeffs`` (optional: none means no distortion;
    4, 5, 8, 12 or 14 values, the tilt terms of 14 must be 0); ``image_width`` / ``width`` and
    ``image_height`` / ``height``. The model is cv2.fisheye (Kannala-Brandt, 4 coefficients,
    ``FisheyeCamera``) where ``fisheye_model`` is non-zero or ``distortion_model`` is
    fisheye / equidistant / kannala_brandt, else OpenCV's pinhole model (``OpenCVCamera``;
    ``distortion_model`` plumb_bob / rational_polynomial / radtan / opencv). OpenCV's cx, cy get
    +0.5 (its pixel centres sit at integers); the camera is at the identity pose with depth "z"."""
    path = Path(path)
    text = path.read_text()
    head = text.lstrip()
    if head.startswith("<"):
        data = _parse_fs_xml(text, path)
    elif head.startswith("{"):
        data = _fs_json_matrices(_load_json(path, _fs_json_specials(text)), path)
    else:
        data = _FsYaml(text, path).parse()
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of keys at the top level")
    Kkey, K = _fs_key(data, _K_KEYS, path, required=True)
    K = _fs_matrix(K, path, Kkey)
    Dkey, D = _fs_key(data, _D_KEYS, path)
    D = np.zeros(0) if D is None else _fs_matrix(D, path, Dkey).ravel()
    size = []
    for keys in (_W_KEYS, _H_KEYS):
        k, v = _fs_key(data, keys, path, required=True)
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise ValueError(f"{path}: key {k!r} must be a positive integer, got {v!r}")
        size.append(v)
    _, fe = _fs_key(data, ("fisheye_model",), path)
    _, dm = _fs_key(data, ("distortion_model",), path)
    if dm is not None and (not isinstance(dm, str) or dm.lower() not in _FISHEYE_MODELS + _PLAIN_MODELS):
        raise ValueError(f"{path}: key 'distortion_model': {dm!r} is not one of "
                         f"{', '.join(_FISHEYE_MODELS + _PLAIN_MODELS)}")
    fisheye = bool(fe) or (dm is not None and dm.lower() in _FISHEYE_MODELS)
    try:
        if fisheye:
            cam: Camera = FisheyeCamera.from_opencv(K, D)
        else:
            if D.size == 14:
                if np.any(D[12:]):
                    raise ValueError(f"the tilted-sensor terms tauX, tauY = {D[12:].tolist()} are not supported")
                D = D[:12]
            cam = OpenCVCamera.from_opencv(K, D)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: keys {Kkey!r}, {Dkey!r}: {e}") from None
    return cam, (size[0], size[1])


def write_opencv_calibration(path: Any, camera: Camera, width: int, height: int) -> None:
    """Write the intrinsics of ``camera`` as a calibration file ``cv2.FileStorage`` reads: YAML
    1.0 (``%YAML:1.0``), or JSON for a ``.json`` path, with image_width, image_height,
    fisheye_model, camera_matrix (cx, cy - 0.5) and distortion_coefficients (5, 8 or 12 values;
    4 for a fisheye). Pinhole, OpenCVCamera and FisheyeCamera with k1..k4 only; the pose and depth
    kind are not written. ValueError for other cameras."""
    path = Path(path)
    for v, n in ((width, "width"), (height, "height")):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
            raise ValueError(f"{n} must be a positive integer, got {v!r}")
    if isinstance(camera, FisheyeCamera):
        p = camera.params
        extra = {k: v for k, v in p.items() if k not in ("k1", "k2", "k3", "k4", "tangential_after_radial") and v}
        if extra:
            raise ValueError(f"cv2.fisheye has k1..k4 only; the camera has {extra}")
        D, fisheye = [p["k1"], p["k2"], p["k3"], p["k4"]], 1
    elif isinstance(camera, OpenCVCamera):
        d = list(camera.params.values())
        n = 12 if any(d[8:]) else 8 if any(d[5:8]) else 5
        D, fisheye = d[:n], 0
    elif isinstance(camera, Pinhole):
        D, fisheye = [0.0] * 5, 0
    else:
        raise ValueError(f"an OpenCV calibration holds a pinhole camera with OpenCV or fisheye distortion, "
                         f"not a {type(camera).__name__}")
    K = [[camera.fx, camera.skew, camera.cx - 0.5], [0.0, camera.fy, camera.cy - 0.5], [0.0, 0.0, 1.0]]
    Kd = [float(x) for row in K for x in row]
    D = [float(x) for x in D]
    if path.suffix.lower() == ".json":
        mat = lambda r, c, d: {"type_id": "opencv-matrix", "rows": r, "cols": c, "dt": "d", "data": d}  # noqa: E731
        obj = {"image_width": int(width), "image_height": int(height), "fisheye_model": fisheye,
               "camera_matrix": mat(3, 3, Kd), "distortion_coefficients": mat(len(D), 1, D)}
        path.write_text(json.dumps(obj, indent=4, allow_nan=False) + "\n")
        return

    def mat_yaml(name, r, c, d):
        return (f"{name}: !!opencv-matrix\n   rows: {r}\n   cols: {c}\n   dt: d\n"
                f"   data: [ {', '.join(map(_fmt, d))} ]\n")
    path.write_text(f"%YAML:1.0\n---\nimage_width: {int(width)}\nimage_height: {int(height)}\n"
                    f"fisheye_model: {fisheye}\n" + mat_yaml("camera_matrix", 3, 3, Kd)
                    + mat_yaml("distortion_coefficients", len(D), 1, D))


def _fs_key(data: dict, names: tuple[str, ...], path: Path, required: bool = False):
    want = {n.lower() for n in names}
    found = [k for k in data if isinstance(k, str) and k.lower() in want]
    if len(found) > 1:
        raise ValueError(f"{path}: keys {', '.join(map(repr, found))} say the same thing; give one")
    if not found:
        if required:
            raise ValueError(f"{path}: missing key {names[0]!r} (or {', '.join(map(repr, names[1:]))})")
        return names[0], None
    return found[0], data[found[0]]


_DT = re.compile(r"^(\d*)([uciwfdhr])$")


def _fs_matrix(v: Any, path: Path, key: str) -> np.ndarray:
    """A matrix value: the array of an ``opencv-matrix`` / ``opencv-nd-matrix``, a rows/cols/data
    map, or a (nested) list of numbers."""
    if isinstance(v, np.ndarray):
        return v
    if isinstance(v, dict):
        return _fs_build_matrix(v, f"{path}: key {key!r}")
    if isinstance(v, list) and Camera._numeric(v):
        return np.array(v, dtype=np.float64)
    raise ValueError(f"{path}: key {key!r} must be a matrix, got {v!r}")


def _fs_build_matrix(m: dict, where: str) -> np.ndarray:
    data = m.get("data")
    if not isinstance(data, list) or not (data == [] or Camera._numeric(data)):
        raise ValueError(f"{where}: matrix 'data' must be a list of numbers, got {data!r}")
    dt = m.get("dt", "d")
    mt = _DT.match(dt) if isinstance(dt, str) else None
    if mt is None:
        raise ValueError(f"{where}: matrix 'dt' must be an OpenCV type code such as 'd' or '3f', got {dt!r}")
    ch = int(mt.group(1) or 1)
    if "sizes" in m:
        sizes = m["sizes"]
        if not isinstance(sizes, list) or not all(isinstance(s, int) and s >= 0 for s in sizes):
            raise ValueError(f"{where}: matrix 'sizes' must be a list of non-negative integers, got {sizes!r}")
        shape = tuple(sizes)
    else:
        for k in ("rows", "cols"):
            if not isinstance(m.get(k), int) or m[k] < 0:
                raise ValueError(f"{where}: matrix {k!r} must be a non-negative integer, got {m.get(k)!r}")
        shape = (m["rows"], m["cols"])
    shape = shape + ((ch,) if ch > 1 else ())
    if len(data) != math.prod(shape):
        raise ValueError(f"{where}: matrix of shape {shape} needs {math.prod(shape)} values, 'data' has {len(data)}")
    return np.array(data, dtype=np.float64).reshape(shape)


def _fs_json_specials(text: str) -> str:
    """OpenCV's JSON writes non-finite numbers as .Nan / .Inf / -.Inf: make them JSON's extensions."""
    sub = {".nan": "NaN", ".inf": "Infinity", "-.inf": "-Infinity", "+.inf": "Infinity"}
    return re.sub(r'"(?:\\.|[^"\\])*"|[-+]?\.(?:[Nn][Aa][Nn]|[Ii][Nn][Ff])\b',
                  lambda m: m.group(0) if m.group(0).startswith('"') else sub[m.group(0).lower()], text)


def _fs_json_matrices(v: Any, path: Path, where: str = "") -> Any:
    if isinstance(v, dict):
        if v.get("type_id") in ("opencv-matrix", "opencv-nd-matrix"):
            return _fs_build_matrix(v, f"{path}: key {where!r}")
        return {k: _fs_json_matrices(x, path, k) for k, x in v.items()}
    if isinstance(v, list):
        return [_fs_json_matrices(x, path, where) for x in v]
    return v


def _parse_fs_xml(text: str, path: Path) -> dict:
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise ValueError(f"{path}: not XML ({e})") from None

    def node(el, where):
        kids = list(el)
        tid = el.attrib.get("type_id")
        if tid in ("opencv-matrix", "opencv-nd-matrix"):
            parts = {c.tag: [_fs_scalar(x, path, 0) for x in (c.text or "").split()] for c in kids}
            m = {"data": parts.get("data", []), "dt": "".join(map(str, parts.get("dt", ["d"])))}
            if tid == "opencv-nd-matrix":
                m["sizes"] = parts.get("sizes")
            else:
                m["rows"], m["cols"] = ((parts.get(k) or [None])[0] for k in ("rows", "cols"))
            return _fs_build_matrix(m, f"{path}: key {where!r}")
        if kids:
            return {c.tag: node(c, c.tag) for c in kids}
        s = (el.text or "").strip()
        return _fs_scalar(s, path, 0) if s else None

    return {c.tag: node(c, c.tag) for c in root}


_INT = re.compile(r"^[-+]?\d+$")
_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
_SPECIAL = {".nan": math.nan, ".inf": math.inf, "+.inf": math.inf, "-.inf": -math.inf}


def _fs_scalar(tok: str, path: Path, no: int) -> Any:
    if tok[:1] == '"':
        try:
            return json.loads(tok)
        except json.JSONDecodeError:
            raise ValueError(f"{path}: line {no}: bad quoted string {tok}") from None
    if tok[:1] == "'":
        if len(tok) < 2 or tok[-1] != "'":
            raise ValueError(f"{path}: line {no}: bad quoted string {tok}")
        return tok[1:-1].replace("''", "'")
    if _INT.match(tok):
        return int(tok)
    if _FLOAT.match(tok):
        return float(tok)
    if tok.lower() in _SPECIAL:
        return _SPECIAL[tok.lower()]
    return tok


class _FsYaml:
    """The YAML subset cv2.FileStorage (and ROS) write: block mappings and sequences by
    indentation, flow ``[...]`` / ``{...}`` collections (over several lines), plain and quoted
    scalars, ``#`` comments, ``%`` directives, ``---``, and ``!!opencv-matrix`` /
    ``!!opencv-nd-matrix`` tags (turned into arrays; other tags are ignored)."""

    def __init__(self, text: str, path: Path):
        self.path = path
        self.lines: list[tuple[int, int, str]] = []
        for no, raw in enumerate(text.splitlines(), 1):
            body = raw.lstrip(" ")
            if body.startswith("\t"):
                self.fail(no, "tabs do not indent YAML")
            body = self._uncomment(body).rstrip()
            if not body or body.startswith("%") or body.startswith("---"):
                continue
            if body == "...":
                break
            self.lines.append((no, len(raw) - len(raw.lstrip(" ")), body))

    def fail(self, no: int, msg: str):
        raise ValueError(f"{self.path}: line {no}: {msg}")

    @staticmethod
    def _uncomment(s: str) -> str:
        q = None
        for i, ch in enumerate(s):
            if q:
                if ch == "\\" and q == '"':
                    continue
                if ch == q and not (q == '"' and i > 0 and s[i - 1] == "\\"):
                    q = None
            elif ch in "\"'":
                q = ch
            elif ch == "#" and (i == 0 or s[i - 1] in " \t"):
                return s[:i]
        return s

    def parse(self) -> Any:
        if not self.lines:
            return {}
        val, i = self.block(0, self.lines[0][1])
        if i != len(self.lines):
            self.fail(self.lines[i][0], "unexpected indentation")
        return val

    @staticmethod
    def _dash(c: str) -> bool:
        return c == "-" or c.startswith("- ")

    def block(self, i: int, indent: int):
        return self.seq(i, indent) if self._dash(self.lines[i][2]) else self.map(i, indent)

    def map(self, i: int, indent: int):
        out: dict = {}
        while i < len(self.lines):
            no, ind, c = self.lines[i]
            if ind < indent or (ind == indent and self._dash(c)):
                break
            if ind > indent:
                self.fail(no, "unexpected indentation")
            key, rest = self.key(c, no)
            if key in out:
                self.fail(no, f"key {key!r} appears twice")
            out[key], i = self.node(rest, i, indent, no, allow_seq_here=True)
        return out, i

    def seq(self, i: int, indent: int):
        out = []
        while i < len(self.lines):
            no, ind, c = self.lines[i]
            if ind < indent or (ind == indent and not self._dash(c)):
                break
            if ind > indent:
                self.fail(no, "unexpected indentation")
            rest = c[1:].strip()
            if rest and rest[0] not in "[{\"'!" and self._keyed(rest):
                self.lines[i] = (no, ind + len(c) - len(rest), rest)
                val, i = self.map(i, ind + len(c) - len(rest))
            else:
                val, i = self.node(rest, i, indent, no)
            out.append(val)
        return out, i

    @staticmethod
    def _keyed(s: str) -> bool:
        return bool(re.match(r'^[^\s:"\'\[\]{},]+:(\s|$)', s))

    def key(self, c: str, no: int):
        if c[0] in "\"'":
            end = c.find(c[0], 1)
            while c[0] == '"' and end > 0 and c[end - 1] == "\\":
                end = c.find('"', end + 1)
            if end < 0 or c[end + 1:end + 2] != ":":
                self.fail(no, f"expected 'key: value', got {c!r}")
            return _fs_scalar(c[:end + 1], self.path, no), c[end + 2:].strip()
        m = re.match(r"^([^:]*?):(\s+|$)(.*)$", c)
        if m is None or not m.group(1).strip():
            self.fail(no, f"expected 'key: value', got {c!r}")
        return m.group(1).strip(), m.group(3).strip()

    def node(self, rest: str, i: int, indent: int, no: int, allow_seq_here: bool = False):
        """The value that starts with ``rest`` on line i (its key's or dash's indentation
        ``indent``), and the index of the line after it."""
        tag = None
        if rest.startswith("!"):
            tag, _, rest = rest.partition(" ")
            rest = rest.strip()
        i += 1
        if not rest:
            nxt = self.lines[i] if i < len(self.lines) else None
            if nxt is not None and (nxt[1] > indent or (allow_seq_here and nxt[1] == indent and self._dash(nxt[2]))):
                val, i = self.block(i, nxt[1])
            else:
                val = None
        elif rest[0] in "[{":
            text = rest
            while self._depth(text) > 0:
                if i >= len(self.lines):
                    self.fail(no, "unterminated flow collection")
                text += " " + self.lines[i][2]
                i += 1
            val = self.flow(text, no)
        else:
            val = _fs_scalar(rest, self.path, no)
        if tag in ("!!opencv-matrix", "!!opencv-nd-matrix"):
            if not isinstance(val, dict):
                self.fail(no, f"{tag} must be a mapping")
            val = _fs_build_matrix(val, f"{self.path}: line {no}")
        return val, i

    @staticmethod
    def _depth(s: str) -> int:
        d, q = 0, None
        for i, ch in enumerate(s):
            if q:
                if ch == q and not (q == '"' and s[i - 1] == "\\"):
                    q = None
            elif ch in "\"'":
                q = ch
            elif ch in "[{":
                d += 1
            elif ch in "]}":
                d -= 1
        return d

    def flow(self, s: str, no: int) -> Any:
        pos = 0

        def ws():
            nonlocal pos
            while pos < len(s) and s[pos] in " \t":
                pos += 1

        def token(stops: str) -> str:
            nonlocal pos
            ws()
            start = pos
            if pos < len(s) and s[pos] in "\"'":
                q = s[pos]
                pos += 1
                while pos < len(s) and not (s[pos] == q and not (q == '"' and s[pos - 1] == "\\")):
                    pos += 1
                pos += 1
                return s[start:pos]
            while pos < len(s) and s[pos] not in stops:
                pos += 1
            return s[start:pos].strip()

        def value():
            nonlocal pos
            ws()
            if pos >= len(s):
                self.fail(no, "unterminated flow collection")
            if s[pos] in "[{":
                close = "]" if s[pos] == "[" else "}"
                out: Any = [] if close == "]" else {}
                pos += 1
                while True:
                    ws()
                    if pos < len(s) and s[pos] == close:
                        pos += 1
                        return out
                    if close == "]":
                        out.append(value())
                    else:
                        k = token(":,}")
                        if pos >= len(s) or s[pos] != ":":
                            self.fail(no, f"expected 'key: value' in {{...}}, got {k!r}")
                        pos += 1
                        out[_fs_scalar(k, self.path, no)] = value()
                    ws()
                    if pos < len(s) and s[pos] == ",":
                        pos += 1
                    elif not (pos < len(s) and s[pos] == close):
                        self.fail(no, f"expected ',' or {close!r} at column {pos} of {s!r}")
            tok = token(",]}")
            if tok.startswith("!"):
                tok = tok.partition(" ")[2].strip()
            return _fs_scalar(tok, self.path, no)

        val = value()
        ws()
        if pos != len(s):
            self.fail(no, f"unexpected text after the flow collection: {s[pos:]!r}")
        return val


# === nerfstudio / instant-ngp transforms.json =====================================================
_PERSPECTIVE = ("SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV")
_TRANSFORM_MODELS = _PERSPECTIVE + ("OPENCV_FISHEYE", "EQUIRECTANGULAR")
_INTRINSIC_KEYS = ("fl_x", "fl_y", "cx", "cy", "w", "h")
_DISTORTION_KEYS = ("k1", "k2", "k3", "k4", "p1", "p2")
#: OpenGL camera axes (x right, y up, z backward) to ours (x right, y down, z forward).
_GL = np.array([1.0, -1.0, -1.0])


def read_transforms(path: Any) -> tuple[dict[str, Camera], dict[str, tuple[int, int]]]:
    """``(cameras, sizes)`` by frame ``file_path`` (as written, relative to the file) of a
    nerfstudio / instant-ngp ``transforms.json``.

    ``camera_model``: PINHOLE / SIMPLE_PINHOLE / SIMPLE_RADIAL / RADIAL / OPENCV (the default)
    give a ``Pinhole`` (no distortion) or an ``OpenCVCamera`` with k1, k2, k3 (r^6), p1, p2
    (nerfstudio's k4 multiplies r^8, which OpenCVCamera has no slot for: ValueError unless 0);
    OPENCV_FISHEYE (the default with instant-ngp's ``"is_fisheye": true``) a ``FisheyeCamera``
    with k1..k4 (p1, p2 must be 0; depth "range" where it sees beyond 90 degrees);
    EQUIRECTANGULAR an ``Equirectangular`` of the image size (fl_x, fl_y, cx, cy, if given, must
    be w/2, h, w/2, h/2).

    Intrinsics follow nerfstudio's rule: each of fl_x, fl_y, cx, cy, w, h comes from the top level
    when there (a frame's own value is then ignored; instant-ngp would let it override), else
    every frame must give it; the distortion (k1..k4, p1, p2, or ``distortion_params`` = [k1, k2,
    k3, k4, p1, p2]) comes from the top level when any of it is there (k4 counts too, unlike
    nerfstudio), else from each frame, missing terms 0. ``transform_matrix`` is camera to world in
    OpenGL axes (see the module docstring); rotations off by up to 1e-6 (float32 files) are
    orthonormalised. ``applied_transform`` is not applied: poses stay in the file's world frame."""
    path = Path(path)
    data = _load_json(path)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected an object at the top level")
    model = data.get("camera_model", "OPENCV_FISHEYE" if data.get("is_fisheye") is True else "OPENCV")
    if model not in _TRANSFORM_MODELS:
        raise ValueError(f"{path}: key 'camera_model': {model!r} is not one of {', '.join(_TRANSFORM_MODELS)}")
    frames = data.get("frames")
    if not isinstance(frames, list):
        raise ValueError(f"{path}: key 'frames' must be a list of frames, got {type(frames).__name__}")
    shared_dist = any(k in data for k in _DISTORTION_KEYS + ("distortion_params",))
    cameras: dict[str, Camera] = {}
    sizes: dict[str, tuple[int, int]] = {}
    for n, fr in enumerate(frames):
        where = f"{path}: frames[{n}]"
        if not isinstance(fr, dict):
            raise ValueError(f"{where}: a frame is an object, got {type(fr).__name__}")
        name = fr.get("file_path")
        if not isinstance(name, str):
            raise ValueError(f"{where}: key 'file_path' must be a string, got {name!r}")
        where = f"{where} ({name})"
        if name in cameras:
            raise ValueError(f"{where}: file_path appears twice")

        def get(key: str, src: dict, required: bool = True, default: float = 0.0):
            if key not in src:
                if required:
                    raise ValueError(f"{where}: missing key {key!r} (not at the top level either)")
                return default
            v = src[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{path if src is data else where}: key {key!r} must be a finite number, "
                                 f"got {v!r}")
            return float(v)

        def intr(key: str, required: bool = True):
            return get(key, data if key in data else fr, required, math.nan)

        w, h = intr("w"), intr("h")
        if not (w.is_integer() and h.is_integer() and w > 0 and h > 0):
            raise ValueError(f"{where}: image size w, h = {w}, {h} must be positive integers")
        size = (int(w), int(h))
        M = fr.get("transform_matrix")
        try:
            M = np.array(M, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: key 'transform_matrix' must be a 4x4 list of numbers, got {M!r}") from None
        if M.shape not in ((4, 4), (3, 4)) or not np.all(np.isfinite(M)) or not Camera._numeric(fr["transform_matrix"]):
            raise ValueError(f"{where}: key 'transform_matrix' must be a 4x4 list of finite numbers")
        if M.shape == (4, 4) and np.abs(M[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-9:
            raise ValueError(f"{where}: transform_matrix's last row must be (0, 0, 0, 1), got {M[3].tolist()}")
        R = _rotation_or_fail((M[:3, :3] * _GL).T, f"{where}: transform_matrix")
        t = -(R @ M[:3, 3])
        try:
            if model == "EQUIRECTANGULAR":
                want = {"fl_x": w / 2, "fl_y": h, "cx": w / 2, "cy": h / 2}
                for k, v in want.items():
                    got = intr(k, required=False)
                    if not math.isnan(got) and got != v:
                        raise ValueError(f"EQUIRECTANGULAR needs {k} = {v:g} (w, h = {w:g}, {h:g}), got {got!r}")
                cam: Camera = Equirectangular(w, h, R=R, t=t)
            else:
                fx, fy, cx, cy = (intr(k) for k in ("fl_x", "fl_y", "cx", "cy"))
                src = data if shared_dist else fr
                if "distortion_params" in src:
                    dp = src["distortion_params"]
                    if not (isinstance(dp, list) and len(dp) == 6 and Camera._numeric(dp)):
                        raise ValueError(f"distortion_params must be 6 numbers [k1, k2, k3, k4, p1, p2], got {dp!r}")
                    k1, k2, k3, k4, p1, p2 = map(float, dp)
                else:
                    k1, k2, k3, k4, p1, p2 = (get(k, src, required=False) for k in _DISTORTION_KEYS)
                if model == "OPENCV_FISHEYE":
                    if p1 or p2:
                        raise ValueError(f"OPENCV_FISHEYE with p1, p2 = {p1}, {p2}: only k1..k4 are supported")
                    cam = _colmap.from_colmap("OPENCV_FISHEYE", *size, [fx, fy, cx, cy, k1, k2, k3, k4], R=R, t=t)
                elif k4:
                    raise ValueError(f"k4 = {k4}: nerfstudio's OPENCV k4 multiplies r^8, which OpenCVCamera "
                                     "(OpenCV's k4 is rational) cannot represent")
                elif k1 or k2 or k3 or p1 or p2:
                    cam = OpenCVCamera(fx, fy, cx, cy, k1=k1, k2=k2, p1=p1, p2=p2, k3=k3, R=R, t=t)
                else:
                    cam = Pinhole.from_intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, R=R, t=t)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{where}: {e}") from None
        cameras[name], sizes[name] = cam, size
    return cameras, sizes


def write_transforms(path: Any, cameras: Mapping[str, Camera],
                     sizes: Mapping[str, Any] | tuple[int, int]) -> None:
    """Write posed cameras (file_path -> camera) with their image sizes (file_path -> (w, h), or
    one size for all) as a nerfstudio ``transforms.json``. One camera_model for all: PINHOLE
    (Pinhole cameras), OPENCV (OpenCVCamera with k1, k2, k3, p1, p2 only; Pinhole too),
    OPENCV_FISHEYE (FisheyeCamera with k1..k4 only) or EQUIRECTANGULAR (of the image size); no
    skew. A key is written at the top level where all frames agree, else in every frame (the
    distortion as a group). Depth kinds are not written. ValueError, before writing, otherwise."""
    names = list(cameras)
    size_of = _size_lookup(sizes, names)
    rows, models = [], set()
    for name in names:
        cam = cameras[name]
        if not isinstance(name, str):
            raise ValueError(f"file_path {name!r} must be a string")
        w, h = size_of[name]
        if isinstance(cam, Equirectangular):
            if (cam.width, cam.height) != (w, h):
                raise ValueError(f"{name}: Equirectangular of {cam.width:g} x {cam.height:g} with image size {w} x {h}")
            models.add("EQUIRECTANGULAR")
            intr = {"fl_x": w / 2, "fl_y": float(h), "cx": w / 2, "cy": h / 2}
            dist = None
        elif type(cam) in (Pinhole, OpenCVCamera, FisheyeCamera):
            if cam.skew != 0:
                raise ValueError(f"{name}: transforms.json has no skew, the camera has {cam.skew}")
            p = getattr(cam, "params", {})
            ok = ("k1", "k2", "k3", "k4") if isinstance(cam, FisheyeCamera) else ("k1", "k2", "k3", "p1", "p2")
            extra = {k: v for k, v in p.items() if k not in ok + ("tangential_after_radial",) and v}
            if extra:
                raise ValueError(f"{name}: {type(cam).__name__} terms transforms.json cannot hold: {extra}")
            models.add("OPENCV_FISHEYE" if isinstance(cam, FisheyeCamera) else "OPENCV" if any(p.values())
                       else "PINHOLE")
            intr = {"fl_x": cam.fx, "fl_y": cam.fy, "cx": cam.cx, "cy": cam.cy}
            dist = {k: float(p.get(k, 0.0)) for k in _DISTORTION_KEYS}
        else:
            raise ValueError(f"{name}: transforms.json holds Pinhole, OpenCVCamera, FisheyeCamera or "
                             f"Equirectangular cameras, not {type(cam).__name__}")
        C = cam.center
        c2w = np.eye(4)
        c2w[:3, :3] = cam.R.T * _GL
        c2w[:3, 3] = C
        rows.append((name, {**intr, "w": w, "h": h}, dist, c2w))
    if {"PINHOLE", "OPENCV"} >= models and models:
        models = {"OPENCV"} if "OPENCV" in models else models
    if len(models) > 1:
        raise ValueError(f"transforms.json has one camera_model; these cameras need {', '.join(sorted(models))}")
    out: dict[str, Any] = {"camera_model": models.pop() if models else "PINHOLE"}
    for k in _INTRINSIC_KEYS:
        vals = {r[1][k] for r in rows}
        if len(vals) == 1:
            out[k] = _json_num(vals.pop(), k in ("w", "h"))
    dists = [r[2] for r in rows if r[2] is not None]
    shared = dists and all(d == dists[0] for d in dists)
    if shared and any(dists[0].values()):
        out.update(dists[0])
    frames = []
    for name, intr, dist, c2w in rows:
        fr: dict[str, Any] = {"file_path": name, "transform_matrix": c2w.tolist()}
        fr.update({k: _json_num(v, k in ("w", "h")) for k, v in intr.items() if k not in out})
        if dist is not None and not shared:
            fr.update(dist)
        frames.append(fr)
    out["frames"] = frames
    Path(path).write_text(json.dumps(out, indent=4, allow_nan=False) + "\n")


def _json_num(v: float, integer: bool) -> Any:
    return int(v) if integer else float(v)


def _rotation_or_fail(M: np.ndarray, where: str) -> np.ndarray:
    """M as a rotation: as is within 1e-9 of one, orthonormalised (polar factor) within 1e-6."""
    err = np.abs(M @ M.T - np.eye(3)).max()
    if err > 1e-6 or not np.linalg.det(M) > 0:
        raise ValueError(f"{where}: its rotation part is not a rotation (|R R^T - I| = {err:.3g}, "
                         f"det {np.linalg.det(M):.6g}); scaled or mirrored poses are not supported")
    if err > 1e-9:
        U, _, Vt = np.linalg.svd(M)
        M = U @ Vt
    return M


def _size_lookup(sizes: Any, names: list) -> dict[Any, tuple[int, int]]:
    def check(s, what):
        try:
            w, h = s
        except (TypeError, ValueError):
            raise ValueError(f"{what}: expected (width, height), got {s!r}") from None
        for v in (w, h):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{what}: width and height must be positive integers, got {s!r}")
        return int(w), int(h)

    if isinstance(sizes, Mapping):
        missing = [n for n in names if n not in sizes]
        if missing:
            raise ValueError(f"sizes: no size for {', '.join(map(repr, missing[:5]))}")
        return {n: check(sizes[n], f"sizes[{n!r}]") for n in names}
    s = check(sizes, "sizes")
    return {n: s for n in names}
