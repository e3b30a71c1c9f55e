"""The numpy reference mesh buffers against an independent image-space oracle, hit consistency
on every model, and a closed sphere's silhouette."""

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

import camkernels as ck
from camkernels import reference
from camkernels.conventions import pixel_centers

from _strategies import MODELS, cameras, scale_for
from test_mesh import check_bary_consistent


# --- against an independent image-space oracle -------------------------------------------

def image_space_oracle(V, F, cam, W, H):
    """Rasterize projected vertices with 2D barycentrics (no rays): valid for cameras that map
    lines to lines, with every vertex imaged. Depth: 1/z interpolated (pinhole), z (affine)."""
    pr = cam.project(V)
    uv, z = pr.uv, pr.depth
    c = pixel_centers(W, H)
    best = np.full(len(c), np.inf)
    face = np.full(len(c), -1)
    persp = isinstance(cam, ck.Pinhole)
    for i, (a, b, d) in enumerate(F):
        A, B, C = uv[a], uv[b], uv[d]
        den = (B[1] - C[1]) * (A[0] - C[0]) + (C[0] - B[0]) * (A[1] - C[1])
        if den == 0:
            continue
        l0 = ((B[1] - C[1]) * (c[:, 0] - C[0]) + (C[0] - B[0]) * (c[:, 1] - C[1])) / den
        l1 = ((C[1] - A[1]) * (c[:, 0] - C[0]) + (A[0] - C[0]) * (c[:, 1] - C[1])) / den
        l2 = 1 - l0 - l1
        lam = np.stack([l0, l1, l2], 1)
        inside = lam.min(1) >= 0
        if persp:
            dep = 1.0 / (lam @ (1.0 / z[[a, b, d]]))
        else:
            dep = lam @ z[[a, b, d]]
        better = inside & (dep < best)
        best = np.where(better, dep, best)
        face = np.where(better, i, face)
    return face.reshape(H, W), best.reshape(H, W)


@pytest.mark.parametrize("model", ["Pinhole", "ProjectiveCamera", "Orthographic",
                                   "ScaledOrthographic", "WeakPerspective", "AffineCamera"])
@given(data=st.data())
def test_straight_line_cameras_match_image_space_oracle(model, data):
    W, H = data.draw(st.integers(4, 20)), data.draw(st.integers(4, 20))
    cam = data.draw(cameras(model, W, H))
    if isinstance(cam, ck.ProjectiveCamera):
        cam = cam.pinhole
    seed = data.draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    n = data.draw(st.integers(1, 12))
    V = rng.uniform(-1, 1, (3 * n, 3)) * scale_for(cam)
    F = np.arange(3 * n).reshape(n, 3)
    res = reference.render_mesh(V, F, cam, W, H)
    amb = reference.ambiguous_mesh(V, F, cam, W, H)
    face, depth = image_space_oracle(V, F, cam, W, H)
    ok = ~amb
    np.testing.assert_array_equal(res.face[ok], face[ok])
    hit = ok & (face >= 0)
    np.testing.assert_allclose(res.depth[hit], depth[hit], rtol=1e-6)
    check_bary_consistent(res, V, F, cam)
    assert amb.mean() < 0.5


@pytest.mark.parametrize("model", MODELS)
@given(data=st.data())
def test_every_model_hits_are_consistent(model, data):
    W, H = data.draw(st.integers(2, 16)), data.draw(st.integers(2, 16))
    cam = data.draw(cameras(model, W, H))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    dim = cam.world_dim
    n = data.draw(st.integers(0, 10))
    V = rng.uniform(-1, 1, (dim * n, dim)) * scale_for(cam)
    F = np.arange(dim * n).reshape(n, dim)
    res = reference.render_mesh(V, F, cam, W, 1 if dim == 2 else H)
    check_bary_consistent(res, V, F, cam)


def test_closed_sphere_silhouette_has_no_holes():
    m = trimesh.creation.icosphere(subdivisions=3)
    R, t = ck.geometry.look_at([0.3, 0.2, -4.0], [0, 0, 0])
    cam = ck.Pinhole.from_intrinsics(f=30, cx=16, cy=12, R=R, t=t)
    res = reference.render_mesh(m, None, cam, 32, 24)
    amb = reference.ambiguous_mesh(m, None, cam, 32, 24)
    o, d = cam.rays(pixel_centers(32, 24))
    # distance of each ray from the centre; the faceted sphere lies between r_in and 1
    dd = d / np.linalg.norm(d, axis=1, keepdims=True)
    dist = np.linalg.norm(np.cross(-o, dd), axis=1).reshape(24, 32)
    r_in = np.cos(np.arctan(1.0 / (np.sqrt(3) * 2 ** 3)))  # loose inscribed radius bound
    assert (res.face[(dist < r_in * 0.98) & ~amb] >= 0).all()
    assert (res.face[dist > 1.0] == -1).all()
    check_bary_consistent(res, np.asarray(m.vertices), np.asarray(m.faces), cam)
