"""Camera models (numpy, float64). See ``base.Camera`` for the protocol they share."""

from .affine import AffineCamera, Orthographic, ScaledOrthographic, WeakPerspective
from .base import Camera
from .line import LineCamera
from .paraperspective import ParaPerspective
from .pinhole import Pinhole
from .projective import ProjectiveCamera
from .pushbroom import LinearPushbroom

__all__ = [
    "Camera", "Pinhole", "ProjectiveCamera", "Orthographic", "ScaledOrthographic",
    "WeakPerspective", "ParaPerspective", "AffineCamera", "LinearPushbroom", "LineCamera",
]
