"""Camera models (numpy, float64). ``base.Camera`` is the protocol they share; ``registry`` lists
them (one line a model) and says how to add one. Every registered class is exported here."""

from .base import Camera
from .registry import CLASSES, MODELS

globals().update(CLASSES)

__all__ = ["Camera", *CLASSES]
