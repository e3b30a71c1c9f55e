"""The numpy reference mesh buffers: goldens (including a pushbroom image with curved edges),
an independent image-space oracle for the straight-line cameras, and validation."""

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

import camkernels as ck
from camkernels import reference
from camkernels.conventions import pixel_centers

from _strategies import MODELS, cameras, scale_for

K5 = np.array([[2.0, 0, 2.5], [0, 2.0, 2.5], [0, 0, 1]])
PIN = ck.Pinhole(K5)

# face 0: covers pixels with col + row <= 4 at depth 1; face 1: the whole image at depth 2
V_PIN = np.array([[-1.1, -1.1, 1], [1.3, -1.1, 1], [-1.1, 1.3, 1],
                  [-4, -4, 2.0], [12, -4, 2.0], [-4, 12, 2.0]])
F_PIN = np.array([[0, 1, 2], [3, 4, 5]])
COLS, ROWS = np.meshgrid(np.arange(5), np.arange(5))
LOWER = COLS + ROWS <= 4


def check_bary_consistent(res, V, F, cam):
    """Every hit: the barycentric point projects onto its pixel centre at the stored depth."""
    f = res.face
    ok = f >= 0
    X = np.einsum("pk,pkj->pj", res.bary[ok].astype(np.float64), V[F[f[ok]]])
    pr = cam.project(X)
    centres = pixel_centers(f.shape[-1], 1 if f.ndim == 1 else f.shape[0])
    uv = centres[:, 0] if f.ndim == 1 else centres
    sel = ok.ravel()
    np.testing.assert_allclose(pr.uv, uv[sel], atol=1e-4)
    np.testing.assert_allclose(pr.depth, res.depth[ok], rtol=1e-5, atol=1e-5)
    assert np.all(res.bary[ok] >= -1e-6) and np.allclose(res.bary[ok].sum(-1), 1, atol=1e-5)
    assert (res.bary[~ok] == 0).all() and np.isinf(res.depth[~ok]).all()


def test_golden_pinhole(render=reference.render_mesh):
    res = render(V_PIN, F_PIN, PIN, 5, 5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 0, 1))
    np.testing.assert_array_equal(res.depth, np.where(LOWER, 1, 2).astype(np.float32))
    x, y = (COLS - 2) / 2, (ROWS - 2) / 2
    b1 = np.where(LOWER, (x + 1.1) / 2.4, (2 * x + 4) / 16)
    b2 = np.where(LOWER, (y + 1.1) / 2.4, (2 * y + 4) / 16)
    want = np.stack([1 - b1 - b2, b1, b2], -1).astype(np.float32)
    np.testing.assert_allclose(res.bary, want, atol=2e-7)
    assert res.depth.dtype == np.float32 and res.face.dtype == np.int64 and res.bary.dtype == np.float32
    check_bary_consistent(res, V_PIN, F_PIN, PIN)


def test_golden_tie_goes_to_lower_face(render=reference.render_mesh):
    res = render(V_PIN, np.array([[3, 4, 5], [0, 1, 2], [0, 1, 2]]), PIN, 5, 5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 1, 0))


def test_golden_behind_camera_and_crossing_the_principal_plane(render=reference.render_mesh):
    behind = V_PIN * [1, 1, -1]
    res = render(behind, F_PIN, PIN, 5, 5)
    assert (res.face == -1).all()
    # a wall from z = -1 to z = 3 through the image: only its front part is seen
    V = np.array([[-3, -3, -1.0], [3, -3, -1.0], [0, 3, 3.0]])
    res = render(V, np.array([[0, 1, 2]]), PIN, 5, 5)
    assert (res.depth[res.face == 0] > 0).all() and (res.face == 0).any()
    check_bary_consistent(res, V, np.array([[0, 1, 2]]), PIN)


def test_golden_near_far(render=reference.render_mesh):
    res = render(V_PIN, F_PIN, PIN, 5, 5, near=1.5)
    assert (res.face == 1).all()
    res = render(V_PIN, F_PIN, PIN, 5, 5, far=1.5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 0, -1))


def test_golden_backface_culling(render=reference.render_mesh):
    # both faces are wound with normals +z, away from the camera: back faces
    res = render(V_PIN, F_PIN, PIN, 5, 5, cull_backfaces=True)
    assert (res.face == -1).all()
    res = render(V_PIN, F_PIN[:, ::-1].copy(), PIN, 5, 5, cull_backfaces=True)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 0, 1))


def test_golden_orthographic_sees_negative_depth(render=reference.render_mesh):
    cam = ck.Orthographic(principal_point=(2.5, 2.5))
    V = np.array([[-2.2, -2.2, 0.5], [2.6, -2.2, 0.5], [-2.2, 2.6, 0.5],
                  [-9, -9, -3.0], [20, -9, -3.0], [-9, 20, 5.0]])
    res = render(V, np.array([[0, 1, 2]]), cam, 5, 5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 0, -1))
    np.testing.assert_array_equal(res.depth[LOWER], np.float32(0.5))
    res = render(V, np.array([[0, 1, 2], [3, 4, 5]]), cam, 5, 5)
    # the slanted face 1 passes in front of face 0 where its depth < 0.5
    check_bary_consistent(res, V, np.array([[0, 1, 2], [3, 4, 5]]), cam)
    assert (res.depth < 0).any() and (res.face == 1).any()


def test_golden_paraperspective(render=reference.render_mesh):
    cam = ck.ParaPerspective(K5, zbar=2.0)  # on z = 2: u = x + 2.5, v = y + 2.5
    V = np.array([[-2.2, -2.2, 2.0], [2.6, -2.2, 2.0], [-2.2, 2.6, 2.0]])
    res = render(V, np.array([[0, 1, 2]]), cam, 5, 5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 0, -1))
    np.testing.assert_array_equal(res.depth[LOWER], np.float32(2.0))
    check_bary_consistent(res, V, np.array([[0, 1, 2]]), cam)


def test_golden_pushbroom_curved_edges(render=reference.render_mesh):
    # u = x + 2.5, v = y / z. In the slice x = u - 2.5 the triangle is a segment whose image is
    # v in [5u / (5 + 2u), 5 (10 - u) / (5 + 2u)]: the image of edge AB is a curve.
    cam = ck.LinearPushbroom(np.array([[1.0, 0, 0, 2.5], [0, 1.0, 0, 0], [0, 0, 1.0, 0]]))
    V = np.array([[-2.5, 0, 1.0], [2.5, 5, 3.0], [-2.5, 10, 1.0]])
    F = np.array([[0, 1, 2]])
    res = render(V, F, cam, 5, 5)
    u, v = COLS + 0.5, ROWS + 0.5
    inside = (v >= 5 * u / (5 + 2 * u)) & (v <= 5 * (10 - u) / (5 + 2 * u))
    np.testing.assert_array_equal(res.face, np.where(inside, 0, -1))
    # a straight-edge rasterizer of the projected vertices would also fill (row 3, col 3)
    assert res.face[3, 3] == -1
    check_bary_consistent(res, V, F, cam)


def test_golden_line_camera_segments(render=reference.render_mesh):
    cam = ck.LineCamera(np.array([[2.0, 2.5, 0.0], [0.0, 1.0, 0.0]]))  # u = 2X/Y + 2.5
    V = np.array([[-1.5, 1.0], [1.5, 1.0], [-0.1, 0.5], [1.0, 0.5]])
    F = np.array([[0, 1], [2, 3]])
    res = render(V, F, cam, 5, None)
    np.testing.assert_array_equal(res.face, [0, 0, 1, 1, 1])
    np.testing.assert_array_equal(res.depth, np.array([1, 1, 0.5, 0.5, 0.5], np.float32))
    assert res.bary.shape == (5, 2)
    # pixel 0 centre u = 0.5 -> X = -1: beta = (X + 1.5) / 3
    np.testing.assert_allclose(res.bary[0], [1 - 0.5 / 3, 0.5 / 3], atol=1e-7)
    check_bary_consistent(res, V, F, cam)
    res = render(V, F, cam, 5, None, cull_backfaces=True)
    # segment normals (e_y, -e_x) = (0, -3): facing the camera (looking along +y)
    np.testing.assert_array_equal(res.face, [0, 0, 1, 1, 1])
    res = render(V, F[:, ::-1].copy(), cam, 5, None, cull_backfaces=True)
    assert (res.face == -1).all()


def test_accepts_trimesh_and_batches(render=reference.render_mesh):
    m = trimesh.Trimesh(V_PIN, F_PIN, process=False)
    res = render(m, None, [PIN, PIN], 5, 5)
    assert res.face.shape == (2, 5, 5) and res.bary.shape == (2, 5, 5, 3)
    np.testing.assert_array_equal(res.face[1], np.where(LOWER, 0, 1))


def test_skips_bad_triangles(render=reference.render_mesh):
    V = np.vstack([V_PIN, [[np.nan, 0, 1], [0, 0, 1], [0.5, 0.5, 1]]])
    F = np.array([[6, 7, 8], [7, 7, 8], [0, 1, 2]])  # NaN vertex, degenerate, good
    res = render(V, F, PIN, 5, 5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 2, -1))
    res = render(np.zeros((0, 3)), np.zeros((0, 3), int), PIN, 5, 5)
    assert (res.face == -1).all()


@pytest.mark.parametrize("faces, exc, match", [
    (np.array([[0, 1, 6]]), ValueError, r"faces must index vertices in \[0, 6\)"),
    (np.array([[0, -1, 2]]), ValueError, "faces must index vertices"),
    (np.array([[0.0, 1, 2]]), TypeError, "faces must have an integer dtype"),
    (np.array([[0, 1]]), ValueError, r"faces must have shape \(F, 3\)"),
    ("faces", TypeError, "faces must be an integer array"),
    (None, TypeError, "faces must be given"),
])
def test_bad_faces(faces, exc, match, render=reference.render_mesh):
    with pytest.raises(exc, match=match):
        render(V_PIN, faces, PIN, 5, 5)


def test_bad_vertices_and_flags(render=reference.render_mesh):
    with pytest.raises(ValueError, match=r"vertices must have shape \(N, 3\)"):
        render(V_PIN[:, :2], F_PIN, PIN, 5, 5)
    with pytest.raises(TypeError, match="cull_backfaces must be a bool"):
        render(V_PIN, F_PIN, PIN, 5, 5, cull_backfaces="yes")
    with pytest.raises(ValueError, match="height must be >= 1"):
        render(V_PIN, F_PIN, PIN, 5, 0)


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
