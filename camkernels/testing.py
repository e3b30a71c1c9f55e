"""Internal hooks for camkernels' own tests and benchmarks: not API, they may change at any time.

The library keeps its helpers private; a test that must reach one (a stride limit, the CPU's
thread split, the key decode pass) does so through the names here, so that a refactor keeps one
place in step with the suite."""

from . import _arrays as arrays  # noqa: F401  (monkeypatched: arrays.MAX_STRIDE)
from . import _cpu as cpu  # noqa: F401
from ._arrays import _Sliced as SlicedPoints  # noqa: F401
from ._render_args import render_args  # noqa: F401
from .points import _per_camera as per_camera  # noqa: F401
from .points import _resolve as resolve_keys  # noqa: F401
