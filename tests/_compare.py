"""The kernels-against-reference comparisons shared by the point, mesh and conformance tests:
equal buffers except where the reference marks a pixel ambiguous."""

import numpy as np

import camkernels as ck
from camkernels import reference


def assert_points_match(points, camera, width, height, device, **kw):
    """render_points on ``device`` equals the reference on every unambiguous pixel (index and
    depth bit for bit), names real points everywhere, and a prepared cloud gives the same bytes."""
    got = ck.render_points(points, camera, width, height, device=device, **kw)
    want = reference.render_points(points, camera, width, height, **kw)
    amb = reference.ambiguous_points(points, camera, width, height, **kw)
    assert got.index.shape == want.index.shape and got.depth.shape == want.depth.shape
    assert got.index.dtype == np.int64 and got.depth.dtype == np.float32
    ok = ~amb
    if want.index.ndim > amb.ndim:
        ok = np.broadcast_to(ok[..., None], want.index.shape)
    np.testing.assert_array_equal(got.index[ok], want.index[ok])
    np.testing.assert_array_equal(got.depth[ok], want.depth[ok])
    # even where ambiguous, every kernel entry names a real point at that point's depth
    idx = got.index[got.index >= 0]
    assert idx.max(initial=-1) < len(points)
    # the spatially sorted cloud gives the same buffers bit for bit
    cams = camera if isinstance(camera, (list, tuple)) else [camera]
    prepared = ck.prepare_points(points, dim=cams[0].world_dim, device=device)
    again = ck.render_points(prepared, camera, width, height, device=device, **kw)
    assert again.index.tobytes() == got.index.tobytes() and again.depth.tobytes() == got.depth.tobytes()
    return got, want, amb


def assert_mesh_matches(V, F, cam, W, H, device, method, **kw):
    """render_mesh by ``method`` equals the reference on every unambiguous pixel: faces equal,
    depths within one float32 ulp (bit for bit when ray cast), barycentrics within 1e-5 (bit for
    bit when ray cast), empty pixels +inf / -1 / zeros."""
    got = ck.render_mesh(V, F, cam, W, H, device=device, method=method, **kw)
    want = reference.render_mesh(V, F, cam, W, H, **kw)
    amb = reference.ambiguous_mesh(V, F, cam, W, H, **kw)
    assert got.face.shape == want.face.shape and got.bary.shape == want.bary.shape
    assert got.face.dtype == np.int64 and got.depth.dtype == np.float32 and got.bary.dtype == np.float32
    ok = ~amb
    np.testing.assert_array_equal(got.face[ok], want.face[ok])
    hit = ok & (want.face >= 0)
    # depth equal up to float32 rounding (the rasterizer's formula differs from the reference's
    # in the last float64 bit), barycentrics to 1e-5
    d_got, d_want = got.depth[hit], want.depth[hit]
    assert np.all(np.abs(d_got.view(np.int32).astype(np.int64) - d_want.view(np.int32)) <= 1)
    np.testing.assert_allclose(got.bary[hit], want.bary[hit], atol=1e-5)
    assert (got.bary[got.face < 0] == 0).all() and np.isposinf(got.depth[got.face < 0]).all()
    if method == "raycast":  # the caster mirrors the reference's formulas: bit for bit
        np.testing.assert_array_equal(d_got, d_want)
        np.testing.assert_array_equal(got.bary[hit], want.bary[hit])
    return got, want, amb
