"""The camera protocol every model follows.

A camera maps world points to image coordinates in two stages, as in COLMAP's models:

* ``cam_from_world``: an affine map of the world point (a matrix ``A`` acting on (X, 1)), giving
  the model's camera coordinates (for pose-based models: ``R @ X + t``; for models given as a raw
  matrix: the rows of that matrix);
* ``img_from_cam``: the model's scalar formula giving pixel coordinates and depth.

The Warp kernels in ``camkernels.kernels.cameras`` mirror both stages under the same names.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import numpy as np

from .. import _checks
from ..results import Projection


def random_view(rng: np.random.Generator, width: int, height: int) -> dict[str, Any]:
    """A random pinhole view of the unit ball around the origin, for ``Camera.examples``: R, t,
    its distance ``dist``, focal lengths fx, fy, principal point cx, cy and skew, in pixels."""
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    dist = rng.uniform(2.0, 12.0)
    f = rng.uniform(0.3, 1.5) * max(width, height) * dist / 2.0
    return {"R": R, "t": np.array([*rng.uniform(-0.3, 0.3, 2), dist]), "dist": dist, "fx": f,
            "fy": f * rng.uniform(0.7, 1.4), "cx": rng.uniform(0, width), "cy": rng.uniform(0, height),
            "skew": rng.uniform(-0.1, 0.1) * f}


def apply_linear(A: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``A @ (X, 1)`` for (N, n) points and an (m, n + 1) matrix, evaluated as the kernels do:
    ``((a0 x + a1 y) + a2 z) + a3``, one IEEE operation at a time (no fused multiply-add), so the
    numpy and Warp camera coordinates agree bit for bit."""
    c = A[:, 0] * X[:, :1]
    for j in range(1, X.shape[1]):
        c = c + A[:, j] * X[:, j:j + 1]
    return c + A[:, -1]


def builder_keeping_P(cls):
    """A ``Camera._builder`` for classes built from a matrix P that they normalise: the
    constructor, keeping a P already normalised (to rounding) as given, since normalising it again
    may move its last bits."""
    def build(P):
        cam = cls(P)
        P = _checks.float_matrix(P, "P", cam.P.shape)
        if not np.array_equal(P, cam.P) and np.allclose(P, cam.P, rtol=1e-14, atol=0.0):
            object.__setattr__(cam, "P", P)
        return cam
    return build


class Camera(abc.ABC):
    """Base class of all camera models. Instances are immutable."""

    #: Name of the kernel family that renders this model (one Warp specialisation per family).
    kind: ClassVar[str]
    #: Dimension of the world points (3; 2 for the line camera).
    world_dim: ClassVar[int] = 3
    #: Dimension of the image (2; 1 for the line camera).
    image_dim: ClassVar[int] = 2
    #: Open interval of depths the model images (besides the image-plane checks).
    depth_domain: ClassVar[tuple[float, float]] = (0.0, float("inf"))

    _frozen: bool = False

    @property
    def model(self):
        """This camera's entry in the camera registry (``registry.Model``): its Warp twin and
        what the renderers need to know about it."""
        from .registry import model

        return model(self.kind)

    @property
    def straight_rays(self) -> bool:
        """True when the pixels back-project to straight lines (``rays`` exists)."""
        return self.model.pixels == "rays"

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["Camera"]:
        """A few cameras of this class that see the unit ball around the origin in a width x
        height image (random poses and intrinsics from ``rng``): the conformance tests' cameras."""
        raise NotImplementedError(f"{cls.__name__} declares no examples (see cameras/registry.py)")

    def __setattr__(self, name: str, value: Any) -> None:
        if self._frozen:
            raise AttributeError(f"{type(self).__name__} is immutable; build a new camera instead")
        object.__setattr__(self, name, value)

    def _freeze(self) -> None:
        object.__setattr__(self, "_frozen", True)

    def _memo(self, key: Any, make: Any) -> Any:
        """A value derived from this immutable camera, made once under a hashable ``key`` (the
        kernels' parameters, per-device parameter arrays, the ray caster's last depth span)."""
        cache = self.__dict__.get("_memo_cache")
        if cache is None:
            cache = {}
            object.__setattr__(self, "_memo_cache", cache)
        if key not in cache:
            cache[key] = make()
        return cache[key]

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_memo_cache", None)  # derived (and holding Warp structs): rebuilt on use
        return state

    # --- the two stages -----------------------------------------------------------------
    @abc.abstractmethod
    def linear_stage(self) -> np.ndarray:
        """The matrix ``A`` of ``cam_from_world``: shape (m, world_dim + 1), float64."""

    def cam_from_world(self, points: Any) -> np.ndarray:
        """Camera coordinates ``A @ (X, 1)`` of world points: (N, world_dim) -> (N, m) float64."""
        X = _checks.points_array(points, dim=self.world_dim).astype(np.float64)
        return apply_linear(self.linear_stage(), X)

    @abc.abstractmethod
    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image coordinates and depth from camera coordinates.

        Returns ``(uv, depth)``: uv (N, 2) float64 pixels (line camera (N,)), NaN where the model
        does not image the point; depth (N,) float64 in world units.
        """

    # --- derived ------------------------------------------------------------------------
    def project(self, points: Any, *, near: float | None = None,
                far: float | None = None) -> Projection:
        """Project world points.

        Args:
            points: (N, 3) float array of world points (the line camera: (N, 2)).
            near, far: optional depth clip range, inclusive.

        Returns:
            ``Projection(uv, depth, valid)``: uv (N, 2) float64 pixels (line camera (N,)),
            depth (N,) float64, valid (N,) bool (finite, imaged by the model, inside near/far).
        """
        lo, hi = _checks.near_far(near, far)
        with np.errstate(all="ignore"):
            uv, depth = self.img_from_cam(self.cam_from_world(points))
        ok = np.isfinite(depth) & (depth >= lo) & (depth <= hi)
        ok &= np.isfinite(uv) if uv.ndim == 1 else np.all(np.isfinite(uv), axis=1)
        return Projection(uv=uv, depth=depth, valid=ok)

    @abc.abstractmethod
    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        """The world point seen at image coordinates ``uv`` with depth ``depth``.

        Args:
            uv: (N, 2) pixels (line camera: (N,)).
            depth: scalar or (N,) in world units.

        Returns:
            (N, world_dim) float64 world points; ``project`` maps them back to (uv, depth).
        """

    def depth_bounds(self, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
        """Least and greatest depth of the world box [lo, hi] (the ray casters' depth span): the
        model's depth row (``Model.depth_row``) is affine in X, so its extremes are at corners."""
        dim = len(lo)
        corners = np.array(np.meshgrid(*[[lo[k], hi[k]] for k in range(dim)], indexing="ij")).reshape(dim, -1).T
        dep = apply_linear(self.linear_stage(), corners)[:, self.model.depth_row]
        return float(dep.min()), float(dep.max())

    def ray_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """Matrices ``(Ao, Ad)``, each (world_dim, image_dim + 1), of the viewing rays of models
        whose rays are affine in the pixel: ``origin = Ao @ (uv, 1)``, ``direction = Ad @ (uv, 1)``
        (see :meth:`rays`). The Warp ray casters use the same matrices."""
        raise TypeError(f"{type(self).__name__} has no affine ray stage")

    def raster_stage(self) -> tuple[np.ndarray, bool, np.ndarray]:
        """For models that image straight lines as straight lines (the rasterizer's cameras):
        ``(H, central, anchor)`` with H (4, 4) mapping (X, 1) to (x, y, w, depth), pixels
        ``(x / w, y / w)``; ``central`` says whether rays leave one centre (``anchor`` = that
        centre) or are parallel (``anchor`` = their direction, along which depth grows)."""
        raise TypeError(f"{type(self).__name__} does not image straight lines as straight lines")

    def rays(self, uv: Any) -> tuple[np.ndarray, np.ndarray]:
        """Viewing rays of image points, parametrised by depth: ``X(s) = origin + s * direction``
        has depth ``s`` and projects to ``uv`` (models with ``straight_rays`` only).

        Args:
            uv: (N, 2) pixels (line camera: (N,)).
        Returns:
            origin (N, world_dim) float64 (the point at depth 0) and direction (N, world_dim)
            float64 (the change of the world point per unit of depth).
        """
        if not self.straight_rays:
            raise TypeError(f"{type(self).__name__} pixels back-project to curves, not rays; "
                            "use back_project(uv, depth)")
        uv = _checks.image_coords(uv, "uv", self.image_dim)
        uv = uv[:, None] if uv.ndim == 1 else uv
        Ao, Ad = self.ray_stage()
        return apply_linear(Ao, uv), apply_linear(Ad, uv)

    def _image_coords(self, uv: Any) -> np.ndarray:
        return _checks.image_coords(uv, "uv", self.image_dim)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._repr_fields()})"

    def _repr_fields(self) -> str:
        return ""

    # --- JSON form ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """This camera as a JSON-able dict ``{"model": <class name>, <field>: ...}`` whose fields
        are its class's constructor arguments as floats, nested lists, strings and bools.
        ``Camera.from_dict`` rebuilds a camera with bit-identical projections (``json`` writes
        floats by ``repr``, which round-trips)."""
        return {"model": type(self).__name__,
                **{k: Camera._jsonable(v) for k, v in self._fields().items()}}

    def _fields(self) -> dict[str, Any]:
        """The keyword arguments of ``_builder()`` that rebuild this camera exactly."""
        raise NotImplementedError(f"{type(self).__name__} has no JSON form (define _fields)")

    @classmethod
    def _builder(cls) -> Any:
        """What ``from_dict`` calls with the fields as keywords: the constructor, unless a class
        keeps state its constructor would recompute with other rounding."""
        return cls

    @staticmethod
    def _jsonable(v: Any) -> Any:
        if isinstance(v, (bool, np.bool_, str)) or v is None:
            return bool(v) if isinstance(v, np.bool_) else v
        if isinstance(v, np.ndarray):
            return v.astype(np.float64).tolist()
        if isinstance(v, (list, tuple)):
            return [Camera._jsonable(x) for x in v]
        return float(v)

    @classmethod
    def from_dict(cls, d: Any, *, where: str = "camera") -> "Camera":
        """The camera of a ``to_dict`` dict: the class named by ``d["model"]`` (any class in
        ``registry.CLASSES``; a subclass of ``cls`` when called on one) built from the other
        keys. ValueError naming ``where`` and the field for an unknown model, a missing or
        unknown field, a value of the wrong kind (numbers, lists of numbers, or the string /
        bool of a string / bool field) or one the constructor rejects."""
        import inspect

        from .registry import CLASSES

        if not isinstance(d, dict):
            raise ValueError(f"{where}: a camera is a dict with a 'model' key, got {type(d).__name__}")
        if "model" not in d:
            raise ValueError(f"{where}: missing field 'model' (the camera class: {', '.join(CLASSES)})")
        name = d["model"]
        sub = CLASSES.get(name) if isinstance(name, str) else None
        if sub is None:
            raise ValueError(f"{where}: field 'model': unknown camera model {name!r} "
                             f"(registered: {', '.join(CLASSES)})")
        if not issubclass(sub, cls):
            raise ValueError(f"{where}: field 'model': {name} is not a {cls.__name__}")
        build = sub._builder()
        params = {n: p for n, p in inspect.signature(build).parameters.items()
                  if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
        fields = {k: v for k, v in d.items() if k != "model"}
        for k in fields:
            if k not in params:
                raise ValueError(f"{where}: unknown field {k!r} of {name} (its fields: {', '.join(params)})")
        for n, p in params.items():
            if p.default is p.empty and n not in fields:
                raise ValueError(f"{where}: missing field {n!r} of {name}")
        for k, v in fields.items():
            default = params[k].default
            if isinstance(default, (str, bool)):
                if type(v) is not type(default):
                    raise ValueError(f"{where}: field {k!r} of {name} must be a "
                                     f"{type(default).__name__}, got {v!r}")
            elif not (v is None and default is None) and not Camera._numeric(v):
                raise ValueError(f"{where}: field {k!r} of {name} must be a number or a (nested) "
                                 f"list of numbers, got {v!r}")
        try:
            return build(**fields)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{where}: {name}: {e}") from e

    @staticmethod
    def _numeric(v: Any) -> bool:
        if isinstance(v, (list, tuple)):
            return len(v) > 0 and all(Camera._numeric(x) for x in v)
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
