"""A scene's views as one BOP scene folder (the BOP toolkit's scenewise format):

* ``scene_camera.json``: per image ``cam_K`` (row-major, OpenCV's pixel convention: our
  principal point minus 0.5), ``depth_scale``, ``cam_R_w2c`` (row-major), ``cam_t_w2c`` (mm);
* ``scene_gt.json``: per image a list of ``{"cam_R_m2c", "cam_t_m2c" (mm), "obj_id"}``;
* ``scene_gt_info.json``: per image and object ``bbox_obj``, ``bbox_visib`` ((x, y, w, h)),
  ``px_count_all``, ``px_count_valid``, ``px_count_visib``, ``visib_fract``, from the exact
  buffers (``Scene.info``; every silhouette pixel has a rendered depth, so valid = all);
* ``depth/{im:06d}.png`` (16-bit, ``depth_mm = value * depth_scale``), ``mask/`` and
  ``mask_visib/`` ``{im:06d}_{gt:06d}.png`` (8-bit, 255 inside).

Scene units become millimetres by ``mm_per_unit``. Only pinhole cameras have BOP's ``cam_K``.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import _checks, writers
from .cameras.pinhole import Pinhole
from .scene import Scene


def _rows(M: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(M, np.float64).ravel()]


def write_bop(folder: Any, scene: Scene, cameras: Any, width: int, height: int, *, mm_per_unit: float = 1.0,
              depth_scale: float = 0.1, first_id: int = 0, **render: Any) -> dict:
    """Render ``scene`` through each camera (Pinhole) and write the BOP scene folder ``folder``
    (made if missing); image ids count from ``first_id``. ``render``: ``Scene.render`` keywords.
    Returns the three JSON documents as dicts. Depths that do not fit the 16-bit PNG are
    reported by ``writers.write_depth_png``'s warning."""
    cams = list(cameras) if isinstance(cameras, (list, tuple)) else [cameras]
    for i, c in enumerate(cams):
        if not isinstance(c, Pinhole):
            raise ValueError(f"cameras[{i}]: BOP stores a pinhole K, got {type(c).__name__}")
    mm = _checks.real_scalar(mm_per_unit, "mm_per_unit", positive=True)
    for sub in ("depth", "mask", "mask_visib"):
        os.makedirs(os.path.join(folder, sub), exist_ok=True)
    cam_doc, gt_doc, info_doc = {}, {}, {}
    for k, cam in enumerate(cams):
        im = first_id + k
        buf = scene.render(cam, width, height, **render)
        info = scene.info(cam, width, height, buffers=buf, **render)
        K = cam.K.copy()
        K[0, 2] -= 0.5
        K[1, 2] -= 0.5
        cam_doc[str(im)] = {"cam_K": _rows(K), "depth_scale": float(depth_scale), "cam_R_w2c": _rows(cam.R),
                            "cam_t_w2c": _rows(cam.t * mm)}
        depth_mm = np.asarray(buf.depth, np.float64) * mm
        writers.write_depth_png(os.path.join(folder, "depth", f"{im:06d}.png"), depth_mm, depth_scale)
        gts, infos = [], []
        for gt, obj in enumerate(scene.ids):
            T = scene.pose(obj)
            R = cam.R @ T[:3, :3]
            t = (cam.R @ T[:3, 3] + cam.t) * mm
            gts.append({"cam_R_m2c": _rows(R), "cam_t_m2c": _rows(t), "obj_id": int(obj)})
            o = info[obj]
            infos.append({"bbox_obj": list(o.bbox_obj), "bbox_visib": list(o.bbox_visib),
                          "px_count_all": o.px_count_all, "px_count_valid": o.px_count_all,
                          "px_count_visib": o.px_count_visib, "visib_fract": float(o.visib_fract)})
            for sub, m in (("mask", o.mask), ("mask_visib", o.mask_visib)):
                writers.write_mask_png(os.path.join(folder, sub, f"{im:06d}_{gt:06d}.png"), m)
        gt_doc[str(im)] = gts
        info_doc[str(im)] = infos
    for name, doc in (("scene_camera", cam_doc), ("scene_gt", gt_doc), ("scene_gt_info", info_doc)):
        writers.write_json(os.path.join(folder, f"{name}.json"), doc)
    return {"scene_camera": cam_doc, "scene_gt": gt_doc, "scene_gt_info": info_doc}
