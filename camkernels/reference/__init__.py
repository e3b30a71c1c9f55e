"""The numpy reference implementation: brute force, float64, the definition of every buffer.

``render_points`` / ``render_mesh`` take the same arguments (less ``device``, ``chunk_size``,
``as_numpy`` and ``method``) and return the same result types as the Warp-backed
``camkernels.render_points`` / ``camkernels.render_mesh``; a sequence of cameras of one model is
a batch there too. ``ambiguous_points`` / ``ambiguous_mesh`` (same arguments) mark the pixels
whose content depends on rounding: a projection within ``points.EDGE_EPS`` (or its propagated
float64 error bound) of a pixel edge or splat circle, a depth at a clip bound, competing depths
whose float32 order could flip; for meshes, a centre within ``edge_eps`` px of a candidate's
edge, depths within ``depth_rtol``, or a hit point off its face's box (a ray in the face's
plane). The kernel tests demand exact equality everywhere else. Brute force costs pixels x
points (faces): for checks at small sizes, not for production renders.
"""

from .mesh import ambiguous_mesh, render_mesh
from .points import ambiguous_points, render_points

__all__ = ["render_points", "ambiguous_points", "render_mesh", "ambiguous_mesh"]
