"""Point buffers of every implementation (numpy reference, Warp on each device): hand-computed
5x5 goldens per camera family, semantics and argument validation."""

import numpy as np
import pytest

import camkernels as ck

from _impls import RENDER_POINTS

INF = np.inf


@pytest.fixture(params=list(RENDER_POINTS))
def render(request):
    return RENDER_POINTS[request.param]

# --- goldens: (camera, points, kwargs, {(row, col): [indices...]}, {(row, col): [depths...]}) ----

PIN = ck.Pinhole(np.array([[2.0, 0, 2.5], [0, 2.0, 2.5], [0, 0, 1]]))
PIN_POINTS = np.array([
    [0, 0, 1],          # 0 -> (2.5, 2.5) pixel (2, 2), depth 1
    [0, 0, 2],          # 1 -> same pixel, behind 0
    [1, 0, 1],          # 2 -> (4.5, 2.5)
    [0, 0, -1],         # 3 behind the camera
    [1, 1, 0],          # 4 on the principal plane z = 0
    [2, 0, 1],          # 5 off-image (u = 6.5)
    [-1.25, -1.25, 1],  # 6 -> (0, 0): the top-left corner belongs to pixel (0, 0)
    [1.25, 0, 1],       # 7 -> u = 5.0: the right border is outside
    [0.5, 0.5, 2],      # 8 -> (3, 3), depth 2
    [0.25, 0.25, 1],    # 9 -> (3, 3), depth 1
    [-0.5, 0.5, 1],     # 10 -> (1.5, 3.5)
    [-0.5, 0.5, 1],     # 11 duplicate of 10: equal depth, higher index
    [-1, 1, 2],         # 12 -> (1.5, 3.5), depth 2
    [np.nan, 0, 1],     # 13 NaN: skipped
    [0, np.inf, 1],     # 14 Inf: skipped
    [1e30, 1e30, 1],    # 15 huge: off-image, no overflow
])

GOLDENS = {
    "pinhole": (PIN, PIN_POINTS, {},
                {(2, 2): [0], (2, 4): [2], (0, 0): [6], (3, 3): [9], (3, 1): [10]}),
    "pinhole k=3": (PIN, PIN_POINTS, {"k": 3},
                    {(2, 2): [0, 1], (2, 4): [2], (0, 0): [6], (3, 3): [9, 8], (3, 1): [10, 11, 12]}),
    "pinhole near/far": (PIN, PIN_POINTS, {"near": 1.5, "far": 2.0},
                         {(2, 2): [1], (3, 3): [8], (3, 1): [12]}),
    "pinhole radius 1": (PIN, np.array([[0, 0, 1.0]]), {"radius": 1.0},
                         {(2, 2): [0], (1, 2): [0], (3, 2): [0], (2, 1): [0], (2, 3): [0]}),
    "pinhole radius 1.5": (PIN, np.array([[0, 0, 1.0]]), {"radius": 1.5},
                           {(r, c): [0] for r in (1, 2, 3) for c in (1, 2, 3)}),
    "pinhole radius off-image": (PIN, np.array([[-1.5, 0, 1.0], [0.5, 0, 1.0]]),
                                 {"radius": 1.0, "k": 2},
                                 # point 0 at (-0.5, 2.5) reaches the centre (0.5, 2.5);
                                 # point 1 at (3.5, 2.5) covers a plus around (2, 3)
                                 {(2, 0): [0], (2, 3): [1], (1, 3): [1], (3, 3): [1],
                                  (2, 2): [1], (2, 4): [1]}),
    "pinhole radius tie": (PIN, np.array([[0.5, 0, 1.0], [0, 0, 1.0]]), {"radius": 1.0},
                           # both cover (2, 2) and (2, 3) at depth 1: index 0 wins
                           {(2, 3): [0], (1, 3): [0], (3, 3): [0], (2, 4): [0],
                            (2, 2): [0], (1, 2): [1], (3, 2): [1], (2, 1): [1]}),
    "orthographic": (ck.Orthographic(principal_point=(2.5, 2.5)),
                     np.array([[0, 0, 1.0], [0, 0, -3.0], [1.9, 1.9, 0.0], [-2.5, -2.5, 7.0]]), {},
                     {(2, 2): [1], (4, 4): [2], (0, 0): [3]}),
    "orthographic near": (ck.Orthographic(principal_point=(2.5, 2.5)),
                          np.array([[0, 0, 1.0], [0, 0, -3.0]]), {"near": -1.0},
                          {(2, 2): [0]}),
    "scaled orthographic": (ck.ScaledOrthographic(k=2.0, principal_point=(2.5, 2.5)),
                            np.array([[0.5, -0.5, 4.0], [1.0, 1.0, 1.0]]), {},
                            {(1, 3): [0], (4, 4): [1]}),
    "weak perspective": (ck.WeakPerspective(alpha_x=2.0, alpha_y=0.5, principal_point=(2.5, 2.5)),
                         np.array([[1.0, 2.0, 4.0], [-1.0, -4.0, 1.0]]), {},
                         {(3, 4): [0], (0, 0): [1]}),
    "affine": (ck.AffineCamera(np.array([[1.0, 1.0, 0.0, 2.5], [0.0, 1.0, 0.0, 2.5], [0, 0, 0, 1]])),
               np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]), {},
               # u = x + y + 2.5, v = y + 2.5
               {(3, 4): [0], (3, 2): [1]}),
    "at infinity": (ck.ProjectiveCamera(np.array([[1.0, 0, 0, 2.5], [0, 1.0, 0, 2.5], [0.25, 0, 0, 1]])),
                    np.array([[0, 0, 3.0], [1, 0, 5.0], [-4, 0, 0.0], [-2, 0, 0.0], [2, 1, 0.0],
                              [0, 0, -2.0]]), {},
                    # w = 0.25 x + 1; depth = z
                    {(2, 2): [5], (2, 3): [4]}),
    "paraperspective": (ck.ParaPerspective(np.array([[2.0, 0, 2.5], [0, 2.0, 2.5], [0, 0, 1]]), zbar=2.0),
                        np.array([[1, 0, 2.0], [1, 0, 3.0], [0, 0, 4.0], [1, 1, 1.0], [0, 0, -1.0],
                                  [-2, 0, 3.0]]), {},
                        # g = (4 - z) / 4: 0 -> (3.5, 2.5); 1 -> (3.0, 2.5); 3 -> (4, 4); 5 -> (1.5, 2.5)
                        {(2, 3): [0], (4, 4): [3], (2, 1): [5]}),
    "pushbroom": (ck.LinearPushbroom(np.array([[1.0, 0, 0, 2.5], [0, 1.0, 0, 0], [0, 0, 1.0, 0]])),
                  np.array([[0, 2.5, 1.0], [0, 5.0, 2.0], [1, 1, 0.5], [0, 0, -1.0], [-2.5, 0, 1.0]]), {},
                  {(2, 2): [0], (2, 3): [2], (0, 0): [4]}),
}


def _expected(shape, k, want):
    depth = np.full(shape + ((k,) if k > 1 else ()), INF, np.float32)
    index = np.full(depth.shape, -1, np.int64)
    for pix, idx in want.items():
        for j, i in enumerate(idx):
            sl = pix + ((j,) if k > 1 else ())
            index[sl] = i
    return index


@pytest.mark.parametrize("name", list(GOLDENS))
def test_golden_points(name, render):
    cam, pts, kw, want = GOLDENS[name]
    k = kw.get("k", 1)
    res = render(pts, cam, 5, 5, **kw)
    expect = _expected((5, 5), k, want)
    np.testing.assert_array_equal(res.index, expect)
    # depth is the owner's depth rounded to float32, +inf where empty
    d = cam.project(pts).depth
    exp_depth = np.where(expect >= 0, d[np.maximum(expect, 0)].astype(np.float32), np.float32(INF))
    np.testing.assert_array_equal(res.depth, exp_depth)
    assert res.depth.dtype == np.float32 and res.index.dtype == np.int64


LINE = ck.LineCamera(np.array([[2.0, 2.5, 0.0], [0.0, 1.0, 0.0]]))
LINE_POINTS = np.array([[0, 1.0], [0, 2.0], [1, 1.0], [0, -1.0], [1.25, 1.0], [-1.25, 1.0]])


def test_golden_line_camera(render):
    res = render(LINE_POINTS, LINE, 5, None)
    np.testing.assert_array_equal(res.index, [5, -1, 0, -1, 2])
    np.testing.assert_array_equal(res.depth, np.array([1, INF, 1, INF, 1], np.float32))
    res = render(LINE_POINTS, LINE, 5, 1, k=2)
    np.testing.assert_array_equal(res.index, [[5, -1], [-1, -1], [0, 1], [-1, -1], [2, -1]])
    res = render(LINE_POINTS, LINE, 5, None, radius=1.0)
    # u: 0 -> 2.5, 1 -> 2.5 (depth 2), 2 -> 4.5, 4 -> 5.0, 5 -> 0.0
    np.testing.assert_array_equal(res.index, [5, 0, 0, 0, 2])


def test_batch_of_cameras_stacks(render):
    cams = [PIN, ck.Pinhole(PIN.K, t=[0.25, 0, 0])]
    res = render(PIN_POINTS, cams, 5, 5, k=2)
    assert res.index.shape == (2, 5, 5, 2)
    for i, c in enumerate(cams):
        one = render(PIN_POINTS, c, 5, 5, k=2)
        np.testing.assert_array_equal(res.index[i], one.index)
        np.testing.assert_array_equal(res.depth[i], one.depth)


def test_empty_cloud_and_single_pixel_image(render):
    res = render(np.zeros((0, 3)), PIN, 5, 5)
    assert res.index.shape == (5, 5) and (res.index == -1).all() and np.isinf(res.depth).all()
    res = render(np.array([[0, 0, 1.0]]), ck.Pinhole.from_intrinsics(f=1, cx=0.5, cy=0.5), 1, 1)
    assert res.index.tolist() == [[0]]


def test_many_points_in_one_pixel(render):
    n = 10_000
    rng = np.random.default_rng(0)
    z = rng.integers(1, 50, n).astype(np.float64)  # many exact ties
    pts = np.column_stack([np.zeros(n), np.zeros(n), z])
    res = render(pts, PIN, 5, 5, k=4)
    order = np.lexsort((np.arange(n), z))[:4]
    assert res.index[2, 2].tolist() == order.tolist()
    assert (res.index[res.index[..., 0] < 0] == -1).all()


def test_negative_zero_depth_ties_with_positive_zero(render):
    cam = ck.Orthographic(principal_point=(2.5, 2.5))
    pts = np.array([[0, 0, 0.0], [0, 0, -0.0]])
    res = render(pts[::-1].copy(), cam, 5, 5, k=2)
    assert res.index[2, 2].tolist() == [0, 1]
    assert not np.signbit(res.depth[2, 2]).any()


# --- validation ---------------------------------------------------------------------------

@pytest.mark.parametrize("kw, exc, match", [
    ({"width": 0}, ValueError, "width must be >= 1"),
    ({"height": -2}, ValueError, "height must be >= 1"),
    ({"width": 2.5}, TypeError, "width must be an integer"),
    ({"radius": -1}, ValueError, "radius must be >= 0"),
    ({"radius": np.nan}, ValueError, "radius must be finite"),
    ({"k": 0}, ValueError, "k must be >= 1"),
    ({"k": 65}, ValueError, "k must be <= 64"),
    ({"near": 2, "far": 1}, ValueError, "near must be <= far"),
    ({"near": np.nan}, ValueError, "near must not be NaN"),
    ({"camera": "pinhole"}, TypeError, "camera must be a camera model"),
    ({"camera": []}, ValueError, "non-empty"),
    ({"camera": [PIN, ck.Orthographic()]}, ValueError, "one model"),
    ({"points": np.zeros((3, 2))}, ValueError, r"points must have shape \(N, 3\)"),
    ({"points": np.zeros((3, 3), int)}, TypeError, "floating-point"),
])
def test_bad_arguments(kw, exc, match, render):
    args = {"points": PIN_POINTS, "camera": PIN, "width": 5, "height": 5}
    args.update(kw)
    with pytest.raises(exc, match=match):
        render(args.pop("points"), args.pop("camera"), args.pop("width"), args.pop("height"), **args)


def test_line_camera_rejects_2d_height(render):
    with pytest.raises(ValueError, match="height must be None or 1"):
        render(LINE_POINTS, LINE, 5, 3)
    with pytest.raises(ValueError, match=r"points must have shape \(N, 2\)"):
        render(np.zeros((2, 3)), LINE, 5, None)


def test_cameras_pickle_and_stay_frozen_after_rendering(render):
    """The kernels' parameters are cached on the (immutable) camera, never pickled with it."""
    import pickle

    cam = ck.scenes.default_cameras(16, 12)["AffineCamera"]
    X = ck.scenes.default_points(500)
    a = render(X, cam, 16, 12)
    again = pickle.loads(pickle.dumps(cam))
    assert "_memo_cache" not in again.__dict__
    b = render(X, again, 16, 12)
    np.testing.assert_array_equal(a.index, b.index)
    np.testing.assert_array_equal(a.depth, b.depth)
    with pytest.raises(AttributeError, match="immutable"):
        cam.P = None
