"""camkernels: depth and index buffers of point clouds and meshes through every classical camera
model, with a numpy reference and NVIDIA Warp kernels."""

from . import conventions, geometry, reference, scenes
from .cameras import (AffineCamera, Camera, LineCamera, LinearPushbroom, Orthographic,
                      ParaPerspective, Pinhole, ProjectiveCamera, ScaledOrthographic,
                      WeakPerspective)
from .mesh import DeviceMesh, prepare_mesh, render_mesh
from .points import DevicePoints, prepare_points, project_points, render_points
from .results import MeshBuffers, PointBuffers, Projection

__version__ = "0.1.0"

__all__ = [
    "Camera", "Pinhole", "ProjectiveCamera", "Orthographic", "ScaledOrthographic",
    "WeakPerspective", "ParaPerspective", "AffineCamera", "LinearPushbroom", "LineCamera",
    "project_points", "render_points", "prepare_points", "DevicePoints", "render_mesh", "prepare_mesh", "DeviceMesh", "Projection", "PointBuffers", "MeshBuffers", "geometry", "conventions", "reference", "scenes",
]
