"""Warp twins of the camera models, one module per numpy module (``camkernels/cameras/``), each
with ``Params`` (a struct), ``params(camera)``, the ``cam_from_world`` / ``img_from_cam``
functions and ``RAYS`` (its ray family, ``_common.RayFamily``). Which twin a camera uses is its
registry entry's (``camkernels.cameras.registry``)."""

from types import ModuleType

from camkernels.cameras.registry import MODELS

from ._common import RayFamily

#: The twin module of each registered kind.
KINDS: dict[str, ModuleType] = {kind: m.kernels() for kind, m in MODELS.items()}


def ray_families() -> dict[str, RayFamily]:
    """The distinct ray families of the registered models, by name (the ray casters' kernels are
    generated once per family)."""
    out: dict[str, RayFamily] = {}
    for mod in KINDS.values():
        fam = mod.RAYS
        if fam is not None and out.setdefault(fam.name, fam) is not fam:
            raise ValueError(f"two ray families are named {fam.name!r}")
    return out
