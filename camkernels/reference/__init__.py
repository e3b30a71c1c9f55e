"""The numpy reference implementation: brute force, float64, the definition of every buffer.

``render_points`` / ``render_mesh`` take the same arguments and return the same result types as
the Warp-backed ``camkernels.render_points`` / ``camkernels.render_mesh``; ``ambiguous_points`` /
``ambiguous_mesh`` mark the pixels whose content depends on rounding.
"""

from .mesh import ambiguous_mesh, render_mesh
from .points import ambiguous_points, render_points

__all__ = ["render_points", "ambiguous_points", "render_mesh", "ambiguous_mesh"]
