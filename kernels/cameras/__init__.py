"""Warp twins of the camera models, one module per numpy module, each with ``Params`` (a struct),
``params(camera)``, and the ``cam_from_world`` / ``img_from_cam`` functions. ``KINDS`` maps a
camera's ``kind`` to its module."""

from types import ModuleType

from . import affine, line, paraperspective, pinhole, projective, pushbroom

KINDS: dict[str, ModuleType] = {
    "pinhole": pinhole,
    "projective_at_infinity": projective,
    "affine": affine,
    "paraperspective": paraperspective,
    "pushbroom": pushbroom,
    "line": line,
}

#: World dimension of each kind (the line camera takes 2D points).
WORLD_DIM = {kind: (2 if kind == "line" else 3) for kind in KINDS}
