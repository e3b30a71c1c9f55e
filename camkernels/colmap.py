"""COLMAP's camera models by name: their ids and parameter orders in one table (``MODELS``), and
``from_colmap`` / ``to_colmap`` between COLMAP's (model, width, height, params) and camkernels
cameras. COLMAP's pixel convention is camkernels' (the centre of the top-left pixel at (0.5,
0.5)), so principal points carry over unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from . import _checks
from .cameras.base import Camera
from .cameras.division import DivisionCamera
from .cameras.equirectangular import Equirectangular
from .cameras.eucm import EUCMCamera
from .cameras.fisheye import FisheyeCamera
from .cameras.fov import FOVCamera
from .cameras.opencv import OpenCVCamera
from .cameras.pinhole import Pinhole


@dataclass(frozen=True)
class ColmapModel:
    """One COLMAP camera model: its id, its parameter names in COLMAP's order, and the camkernels
    camera it is (``build(params by name, pose keywords)``)."""

    name: str
    id: int
    params: tuple[str, ...]
    build: Callable[..., Camera]
    #: The depth kind its cameras report unless told otherwise (``from_colmap``).
    depth: str = "z"


def _pinhole(p, *, depth: str, **pose):
    if depth == "range":  # a pinhole reporting range: the distortion-free lens camera
        return OpenCVCamera(**_focal(p), depth=depth, **pose)
    return Pinhole.from_intrinsics(**_focal(p), **pose)


def _focal(p) -> dict[str, float]:
    return {"fx": p.get("fx", p.get("f")), "fy": p.get("fy", p.get("f")), "cx": p["cx"], "cy": p["cy"]}


def _opencv(**names):
    def build(p, **pose):
        return OpenCVCamera(**_focal(p), **{ours: p[theirs] for ours, theirs in names.items()}, **pose)
    return build


def _fisheye(tangential_after_radial: bool = False, **names):
    def build(p, **pose):
        return FisheyeCamera(**_focal(p), **{ours: p[theirs] for ours, theirs in names.items()},
                             tangential_after_radial=tangential_after_radial, **pose)
    return build


def _lens(cls, *names):
    def build(p, **pose):
        return cls(**_focal(p), **{n: p[n] for n in names}, **pose)
    return build


def _equirectangular(p, **pose):
    return Equirectangular(p["w"], p["h"], **pose)


def _table(*models: ColmapModel) -> dict[str, ColmapModel]:
    return {m.name: m for m in models}


#: COLMAP's camera models (``sensor/models.h``), by name.
MODELS: dict[str, ColmapModel] = _table(
    ColmapModel("SIMPLE_PINHOLE", 0, ("f", "cx", "cy"), _pinhole),
    ColmapModel("PINHOLE", 1, ("fx", "fy", "cx", "cy"), _pinhole),
    ColmapModel("SIMPLE_RADIAL", 2, ("f", "cx", "cy", "k"), _opencv(k1="k")),
    ColmapModel("RADIAL", 3, ("f", "cx", "cy", "k1", "k2"), _opencv(k1="k1", k2="k2")),
    ColmapModel("OPENCV", 4, ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"),
                _opencv(k1="k1", k2="k2", p1="p1", p2="p2")),
    ColmapModel("OPENCV_FISHEYE", 5, ("fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"),
                _fisheye(k1="k1", k2="k2", k3="k3", k4="k4")),
    ColmapModel("FULL_OPENCV", 6, ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
                _opencv(k1="k1", k2="k2", p1="p1", p2="p2", k3="k3", k4="k4", k5="k5", k6="k6")),
    ColmapModel("FOV", 7, ("fx", "fy", "cx", "cy", "omega"), _lens(FOVCamera, "omega")),
    ColmapModel("SIMPLE_RADIAL_FISHEYE", 8, ("f", "cx", "cy", "k"), _fisheye(k1="k")),
    ColmapModel("RADIAL_FISHEYE", 9, ("f", "cx", "cy", "k1", "k2"), _fisheye(k1="k1", k2="k2")),
    ColmapModel("THIN_PRISM_FISHEYE", 10,
                ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "sx1", "sy1"),
                _fisheye(k1="k1", k2="k2", k3="k3", k4="k4", p1="p1", p2="p2", s1="sx1", s3="sy1")),
    ColmapModel("RAD_TAN_THIN_PRISM_FISHEYE", 11,
                ("fx", "fy", "cx", "cy", "k0", "k1", "k2", "k3", "k4", "k5", "p0", "p1", "s0", "s1", "s2", "s3"),
                _fisheye(k1="k0", k2="k1", k3="k2", k4="k3", k5="k4", k6="k5", p1="p1", p2="p0", s1="s0",
                         s2="s1", s3="s2", s4="s3", tangential_after_radial=True)),
    ColmapModel("SIMPLE_DIVISION", 12, ("f", "cx", "cy", "k"), _lens(DivisionCamera, "k")),
    ColmapModel("DIVISION", 13, ("fx", "fy", "cx", "cy", "k"), _lens(DivisionCamera, "k")),
    ColmapModel("SIMPLE_FISHEYE", 14, ("f", "cx", "cy"), _fisheye()),
    ColmapModel("FISHEYE", 15, ("fx", "fy", "cx", "cy"), _fisheye()),
    ColmapModel("EUCM", 16, ("fx", "fy", "cx", "cy", "alpha", "beta"), _lens(EUCMCamera, "alpha", "beta")),
    ColmapModel("EQUIRECTANGULAR", 17, ("w", "h"), _equirectangular, depth="range"),
)


def colmap_model(name: Any) -> ColmapModel:
    """The table entry of a COLMAP model name (or id); ValueError naming the known ones."""
    for m in MODELS.values():
        if name == m.name or (isinstance(name, (int, np.integer)) and not isinstance(name, bool) and name == m.id):
            return m
    raise ValueError(f"unknown COLMAP camera model {name!r}; known: {', '.join(MODELS)}")


def from_colmap(model: Any, width: Any, height: Any, params: Any, *, R: Any = None, t: Any = None,
                depth: str | None = None) -> Camera:
    """The camkernels camera of a COLMAP camera (model name or id, image size, params in COLMAP's
    order), at pose (R, t) (world to camera, COLMAP's ``cam_from_world``; default identity).

    ``depth``: "z" or "range"; by default "z", or "range" where the image sees more than 90
    degrees off the axis (a fisheye beyond 180 degrees). Raises ValueError for an unknown model,
    a wrong number of parameters or non-finite ones."""
    m = colmap_model(model)
    width = _checks.positive_int(width, "width")
    height = _checks.positive_int(height, "height")
    p = np.asarray(params, dtype=np.float64).ravel() if not isinstance(params, str) else None
    if p is None or p.size != len(m.params):
        raise ValueError(f"params: COLMAP {m.name} takes {len(m.params)} parameters "
                         f"({', '.join(m.params)}), got {params!r}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"params of COLMAP {m.name} must be finite, got {p.tolist()}")
    named = dict(zip(m.params, (float(x) for x in p)))
    cam = m.build(named, R=R, t=t, depth=depth or m.depth)
    if depth is None and m.depth == "z" and hasattr(cam, "with_depth") and _sees_behind(cam, width, height):
        cam = cam.with_depth("range")
    return cam


def _sees_behind(cam, width: int, height: int) -> bool:
    """Whether some pixel of the image border has a ray 90 degrees or more off the axis."""
    cols = np.linspace(0.0, width, 65)
    rows = np.linspace(0.0, height, 65)
    border = np.concatenate([np.column_stack([cols, np.zeros(65)]), np.column_stack([cols, np.full(65, height)]),
                             np.column_stack([np.zeros(65), rows]), np.column_stack([np.full(65, width), rows])])
    dx, dy, dz = cam.with_depth("range").cam_from_img(border)
    return bool(np.any(~(dz > 0.0) & np.isfinite(dz)))


#: ``to_colmap``: the COLMAP models of each camkernels class, fewest parameters first.
_CANDIDATES: dict[type, tuple[str, ...]] = {
    Pinhole: ("SIMPLE_PINHOLE", "PINHOLE"),
    OpenCVCamera: ("SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV", "FULL_OPENCV"),
    FisheyeCamera: ("SIMPLE_FISHEYE", "FISHEYE", "SIMPLE_RADIAL_FISHEYE", "RADIAL_FISHEYE", "OPENCV_FISHEYE",
                    "THIN_PRISM_FISHEYE", "RAD_TAN_THIN_PRISM_FISHEYE"),
    FOVCamera: ("FOV",),
    DivisionCamera: ("SIMPLE_DIVISION", "DIVISION"),
    EUCMCamera: ("EUCM",),
    Equirectangular: ("EQUIRECTANGULAR",),
}
#: ``to_colmap``: the camkernels field of each COLMAP parameter whose name differs ("f" is fx).
_OURS: dict[str, dict[str, str]] = {
    "SIMPLE_RADIAL": {"k": "k1"},
    "SIMPLE_RADIAL_FISHEYE": {"k": "k1"},
    "THIN_PRISM_FISHEYE": {"sx1": "s1", "sy1": "s3"},
    "RAD_TAN_THIN_PRISM_FISHEYE": {"k0": "k1", "k1": "k2", "k2": "k3", "k3": "k4", "k4": "k5", "k5": "k6",
                                   "p0": "p2", "p1": "p1", "s0": "s1", "s1": "s2", "s2": "s3", "s3": "s4"},
    "EQUIRECTANGULAR": {"w": "width", "h": "height"},
}


def _intrinsic_key(camera: Camera) -> dict[str, Any]:
    """The camera's JSON fields but its pose and depth kind; the order of the fisheye's tangential
    and prism terms counts only where it has some."""
    d = {k: v for k, v in camera.to_dict().items() if k not in ("R", "t", "depth")}
    if "tangential_after_radial" in d and not any(d[k] for k in ("p1", "p2", "s1", "s2", "s3", "s4")):
        del d["tangential_after_radial"]
    return d


def to_colmap(camera: Camera) -> tuple[str, list[float]]:
    """``(model name, params in COLMAP's order)``: the COLMAP model with the fewest parameters that
    represents the camera's intrinsics exactly, so that ``from_colmap(name, w, h, params, R=camera.R,
    t=camera.t)`` projects bit for bit as ``camera`` (the pose and depth kind are not part of
    COLMAP's camera). Pinhole, OpenCVCamera, FisheyeCamera, FOVCamera, DivisionCamera, EUCMCamera
    and Equirectangular; ValueError for other classes and for cameras no COLMAP model holds
    (skew != 0, an OpenCV camera with thin-prism terms, ...)."""
    names = _CANDIDATES.get(type(camera))
    if names is None:
        raise ValueError(f"COLMAP has no camera model for {type(camera).__name__} (it has models for "
                         f"{', '.join(c.__name__ for c in _CANDIDATES)})")
    key = _intrinsic_key(camera)
    if key.get("skew", 0.0) != 0.0 or ("K" in key and key["K"][0][1] != 0.0):
        raise ValueError(f"{camera!r} has skew; COLMAP's camera models have none")
    own = getattr(camera, "params", {})
    depth = getattr(camera, "depth", "z")
    for name in names:
        m = MODELS[name]
        ours = [_OURS.get(name, {}).get(p, "fx" if p == "f" else p) for p in m.params]
        vals = [float(own[o] if o in own else getattr(camera, o)) for o in ours]
        try:
            back = m.build(dict(zip(m.params, vals)), R=None, t=None, depth=depth)
        except (TypeError, ValueError):
            continue
        if type(back) is type(camera) and _intrinsic_key(back) == key:
            return name, vals
    covered = {_OURS.get(names[-1], {}).get(p, p) for p in MODELS[names[-1]].params} | {"f", "fx", "fy"}
    extra = [f"{k}={v!r}" for k, v in key.items() if k not in covered and k != "model" and v]
    raise ValueError(f"no COLMAP camera model represents {camera!r} exactly"
                     + (f": {names[-1]} has no {', '.join(extra)}" if extra else ""))
