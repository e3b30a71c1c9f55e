"""Scenes of several objects: meshes with their own poses (object to world), object ids and
optional categories, rendered together into depth, face, barycentric and instance buffers, and
the exact per-object masks and statistics of BOP's ``scene_gt_info`` (``Scene.info``).

The objects are merged into one world-frame mesh (faces numbered object after object) uploaded
once per set of poses: changing a pose rebuilds it on the next render. ``face`` in the buffers is
the merged face index; ``Scene.face_offsets`` maps it back to (object, its own face).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _checks
from .mesh import prepare_mesh, render_mesh
from .results import MeshBuffers


@dataclass(frozen=True)
class SceneBuffers:
    """``MeshBuffers`` of a scene plus ``instance[m, y, x]`` (int32): the id of the object seen at
    the pixel (-1 where empty)."""

    depth: Any
    face: Any
    bary: Any
    instance: Any

    @property
    def mesh(self) -> MeshBuffers:
        """The depth, face and barycentric buffers as ``MeshBuffers``."""
        return MeshBuffers(depth=self.depth, face=self.face, bary=self.bary)


@dataclass(frozen=True)
class ObjectInfo:
    """One object's visibility in one view, BOP's ``scene_gt_info`` entry: ``mask`` (its own
    silhouette, rendered alone), ``mask_visib`` (the pixels it owns in the scene), their pixel
    counts, ``visib_fract`` (visible / own, 0 for an object not in view) and boxes ``(x, y, w, h)``
    of each mask ((-1, -1, -1, -1) when empty)."""

    obj_id: int
    mask: np.ndarray
    mask_visib: np.ndarray
    px_count_all: int
    px_count_visib: int
    visib_fract: float
    bbox_obj: tuple[int, int, int, int]
    bbox_visib: tuple[int, int, int, int]


def _pose(pose: Any) -> np.ndarray:
    T = np.eye(4) if pose is None else _checks.float_matrix(pose, "pose", (4, 4))
    if np.any(T[3] != (0.0, 0.0, 0.0, 1.0)):
        raise ValueError(f"pose must be a 4x4 rigid transform with last row (0, 0, 0, 1), got {T[3].tolist()}")
    _checks.rotation(T[:3, :3], "pose rotation")
    return T


def _box(mask: np.ndarray) -> tuple[int, int, int, int]:
    rows, cols = np.nonzero(mask)
    if not len(rows):
        return (-1, -1, -1, -1)
    return (int(cols.min()), int(rows.min()), int(cols.max() - cols.min() + 1), int(rows.max() - rows.min() + 1))


class Scene:
    """Objects placed in the world. ``add`` returns the object's id (given or the next free one).

    Example::

        scene = ck.Scene()
        a = scene.add(V, F, pose=T)           # object-to-world 4x4
        buf = scene.render(camera, 640, 480)  # SceneBuffers: depth, face, bary, instance
        info = scene.info(camera, 640, 480)   # {obj_id: ObjectInfo}
    """

    def __init__(self, *, device: str | None = None) -> None:
        self.device = device
        self._objects: dict[int, dict] = {}
        self._merged = None

    @classmethod
    def from_trimesh(cls, scene: Any, *, device: str | None = None) -> "Scene":
        """A scene of a ``trimesh.Scene`` (GLB, glTF, multi-object OBJ): one object per geometry
        node, at the node's world transform, ids 0, 1, ... in graph order."""
        import trimesh

        if isinstance(scene, trimesh.Trimesh):
            scene = trimesh.Scene(scene)
        if not isinstance(scene, trimesh.Scene):
            raise TypeError(f"scene must be a trimesh.Scene or Trimesh, got {type(scene).__name__}")
        out = cls(device=device)
        for node in scene.graph.nodes_geometry:
            T, name = scene.graph[node]
            geom = scene.geometry[name]
            if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
                continue
            out.add(geom.vertices, geom.faces, pose=T, category=str(name))
        return out

    # --- objects ---------------------------------------------------------------------------
    def add(self, vertices: Any, faces: Any, *, pose: Any = None, obj_id: int | None = None,
            category: str | None = None) -> int:
        """Add a triangle mesh (object frame) at ``pose`` (object to world, 4x4; default
        identity); returns its id."""
        V = np.array(_checks.points_array(vertices, "vertices", 3), np.float64)
        F = np.array(_checks.faces_array(faces, len(V), 3), np.int64)
        if obj_id is None:
            obj_id = max(self._objects, default=-1) + 1
        if isinstance(obj_id, bool) or not isinstance(obj_id, (int, np.integer)) or obj_id < 0:
            raise ValueError(f"obj_id must be a non-negative integer, got {obj_id!r}")
        obj_id = int(obj_id)
        if obj_id in self._objects:
            raise ValueError(f"obj_id {obj_id} is already in the scene")
        self._objects[obj_id] = {"V": V, "F": F, "pose": _pose(pose), "category": category}
        self._merged = None
        return obj_id

    def set_pose(self, obj_id: int, pose: Any) -> None:
        """Move object ``obj_id`` (object to world, 4x4)."""
        self._object(obj_id)["pose"] = _pose(pose)
        self._merged = None

    def pose(self, obj_id: int) -> np.ndarray:
        """Object ``obj_id``'s pose (object to world, 4x4)."""
        return self._object(obj_id)["pose"].copy()

    def object(self, obj_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, str | None]:
        """Object ``obj_id`` as (vertices in its frame, faces, pose, category)."""
        o = self._object(obj_id)
        return o["V"].copy(), o["F"].copy(), o["pose"].copy(), o["category"]

    @property
    def ids(self) -> list[int]:
        """The object ids, in face order."""
        return list(self._objects)

    def _object(self, obj_id: int) -> dict:
        try:
            return self._objects[obj_id]
        except KeyError:
            raise ValueError(f"no object {obj_id!r} in the scene (ids: {self.ids})") from None

    @property
    def face_offsets(self) -> dict[int, int]:
        """Object id -> index of its first face in the merged face numbering."""
        out, n = {}, 0
        for i, o in self._objects.items():
            out[i] = n
            n += len(o["F"])
        return out

    def world_mesh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(vertices (V, 3), faces (F, 3), object id of each face (F,) int32) in world frame."""
        Vs, Fs, ids, n = [], [], [], 0
        for i, o in self._objects.items():
            T = o["pose"]
            Vs.append(o["V"] @ T[:3, :3].T + T[:3, 3])
            Fs.append(o["F"] + n)
            ids.append(np.full(len(o["F"]), i, np.int32))
            n += len(o["V"])
        if not Vs:
            raise ValueError("the scene has no objects")
        return np.vstack(Vs), np.vstack(Fs), np.concatenate(ids)

    def _prepared(self):
        if self._merged is None:
            V, F, ids = self.world_mesh()
            self._merged = (prepare_mesh(V, F, device=self.device), ids)
        return self._merged

    # --- rendering ---------------------------------------------------------------------------
    def render(self, camera: Any, width: int, height: int, **kw: Any) -> SceneBuffers:
        """``render_mesh`` of the merged scene (the same keywords: method, near, far,
        cull_backfaces) plus the instance buffer."""
        mesh, ids = self._prepared()
        b = render_mesh(mesh, None, camera, width, height, **kw)
        face = np.asarray(b.face)
        inst = np.full(face.shape, -1, np.int32)
        hit = face >= 0
        inst[hit] = ids[face[hit]]
        return SceneBuffers(depth=b.depth, face=b.face, bary=b.bary, instance=inst)

    def info(self, camera: Any, width: int, height: int, *, buffers: SceneBuffers | None = None,
             **kw: Any) -> dict[int, ObjectInfo]:
        """Each object's ``ObjectInfo`` in this view: ``mask_visib`` from the scene's instance
        buffer (``buffers``, rendered if not given), ``mask`` from rendering the object alone
        with the same keywords."""
        if buffers is None:
            buffers = self.render(camera, width, height, **kw)
        if np.ndim(buffers.instance) != 2:
            raise ValueError("info takes one camera's buffers (render and call it per camera)")
        out = {}
        for i, o in self._objects.items():
            T = o["pose"]
            alone = render_mesh(o["V"] @ T[:3, :3].T + T[:3, 3], o["F"], camera, width, height,
                                device=self.device, **kw)
            mask = np.asarray(alone.face) >= 0
            visib = np.asarray(buffers.instance) == i
            n_all, n_vis = int(mask.sum()), int(visib.sum())
            out[i] = ObjectInfo(obj_id=i, mask=mask, mask_visib=visib, px_count_all=n_all, px_count_visib=n_vis,
                                visib_fract=n_vis / n_all if n_all else 0.0, bbox_obj=_box(mask),
                                bbox_visib=_box(visib))
        return out
