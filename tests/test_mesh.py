"""Mesh buffers of every implementation (numpy reference; Warp "auto" and "raycast" on each
device): hand-computed goldens, including a pushbroom image with curved edges, and validation."""

import numpy as np
import pytest
import trimesh

import camkernels as ck
from camkernels.conventions import pixel_centers

from _impls import RENDER_MESH



@pytest.fixture(params=list(RENDER_MESH))
def render(request):
    return RENDER_MESH[request.param]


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


def test_golden_pinhole(render):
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


def test_golden_tie_goes_to_lower_face(render):
    res = render(V_PIN, np.array([[3, 4, 5], [0, 1, 2], [0, 1, 2]]), PIN, 5, 5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 1, 0))


def test_golden_behind_camera_and_crossing_the_principal_plane(render):
    behind = V_PIN * [1, 1, -1]
    res = render(behind, F_PIN, PIN, 5, 5)
    assert (res.face == -1).all()
    # a wall from z = -1 to z = 3 through the image: only its front part is seen
    V = np.array([[-3, -3, -1.0], [3, -3, -1.0], [0, 3, 3.0]])
    res = render(V, np.array([[0, 1, 2]]), PIN, 5, 5)
    assert (res.depth[res.face == 0] > 0).all() and (res.face == 0).any()
    check_bary_consistent(res, V, np.array([[0, 1, 2]]), PIN)


def test_golden_near_far(render):
    res = render(V_PIN, F_PIN, PIN, 5, 5, near=1.5)
    assert (res.face == 1).all()
    res = render(V_PIN, F_PIN, PIN, 5, 5, far=1.5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 0, -1))


def test_golden_backface_culling(render):
    # both faces are wound with normals +z, away from the camera: back faces
    res = render(V_PIN, F_PIN, PIN, 5, 5, cull_backfaces=True)
    assert (res.face == -1).all()
    res = render(V_PIN, F_PIN[:, ::-1].copy(), PIN, 5, 5, cull_backfaces=True)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 0, 1))


@pytest.mark.parametrize("model", ["Pinhole", "Orthographic", "LinearPushbroom"])
def test_front_faces_run_counter_clockwise_in_the_image(render, model):
    """The documented winding rule of cull_backfaces: a face is kept iff its vertices' images
    run counter-clockwise as displayed (x right, y down), signed area
    (u1 - u0)(v2 - v0) - (u2 - u0)(v1 - v0) < 0."""
    cams = {"Pinhole": PIN, "Orthographic": ck.Orthographic(principal_point=(2.5, 2.5)),
            "LinearPushbroom": ck.LinearPushbroom(np.array([[1.0, 0, 0, 2.5], [0, 1.0, 0, 0],
                                                           [0, 0, 1.0, 0]]))}
    cam = cams[model]
    V = np.array([[-0.6, -0.6, 1.0], [-0.6, 0.7, 1.0], [0.7, -0.6, 1.0]])
    if model == "Orthographic":
        V = V * 3.0
    if model == "LinearPushbroom":
        V = V * np.array([3.0, 1.0, 1.0]) + np.array([0.0, 2.5, 0.0])
    for F in ([[0, 1, 2]], [[0, 2, 1]]):
        uv = cam.project(V[F[0]]).uv
        area = (uv[1, 0] - uv[0, 0]) * (uv[2, 1] - uv[0, 1]) - (uv[2, 0] - uv[0, 0]) * (uv[1, 1] - uv[0, 1])
        kept = (render(V, np.array(F), cam, 5, 5, cull_backfaces=True).face >= 0).any()
        assert (render(V, np.array(F), cam, 5, 5).face >= 0).any()
        assert kept == (area < 0), (F, area)


def test_golden_orthographic_sees_negative_depth(render):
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


def test_golden_paraperspective(render):
    cam = ck.ParaPerspective(K5, zbar=2.0)  # on z = 2: u = x + 2.5, v = y + 2.5
    V = np.array([[-2.2, -2.2, 2.0], [2.6, -2.2, 2.0], [-2.2, 2.6, 2.0]])
    res = render(V, np.array([[0, 1, 2]]), cam, 5, 5)
    np.testing.assert_array_equal(res.face, np.where(LOWER, 0, -1))
    np.testing.assert_array_equal(res.depth[LOWER], np.float32(2.0))
    check_bary_consistent(res, V, np.array([[0, 1, 2]]), cam)


def test_golden_pushbroom_curved_edges(render):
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


def test_golden_line_camera_segments(render):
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


def test_accepts_trimesh_and_batches(render):
    m = trimesh.Trimesh(V_PIN, F_PIN, process=False)
    res = render(m, None, [PIN, PIN], 5, 5)
    assert res.face.shape == (2, 5, 5) and res.bary.shape == (2, 5, 5, 3)
    np.testing.assert_array_equal(res.face[1], np.where(LOWER, 0, 1))


def test_skips_bad_triangles(render):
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
def test_bad_faces(faces, exc, match, render):
    with pytest.raises(exc, match=match):
        render(V_PIN, faces, PIN, 5, 5)


def test_bad_vertices_and_flags(render):
    with pytest.raises(ValueError, match=r"vertices must have shape \(N, 3\)"):
        render(V_PIN[:, :2], F_PIN, PIN, 5, 5)
    with pytest.raises(TypeError, match="cull_backfaces must be a bool"):
        render(V_PIN, F_PIN, PIN, 5, 5, cull_backfaces="yes")
    with pytest.raises(ValueError, match="height must be >= 1"):
        render(V_PIN, F_PIN, PIN, 5, 0)


def test_a_mesh_object_brings_its_own_faces(render):
    box = trimesh.creation.box()
    with pytest.raises(TypeError, match="faces must be None when vertices is a mesh"):
        render(box, np.asarray(box.faces), PIN, 5, 5)
    with pytest.raises(TypeError, match="faces must be None when vertices is a mesh"):
        ck.prepare_mesh(box, np.asarray(box.faces))
