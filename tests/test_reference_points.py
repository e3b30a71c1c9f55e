"""The reference's ambiguity marks: exactly the pixels whose content float64 rounding could
change, and no others."""

import numpy as np

import camkernels as ck
from camkernels import reference

PIN = ck.Pinhole(np.array([[2.0, 0, 2.5], [0, 2.0, 2.5], [0, 0, 1]]))


def test_ambiguity_marks_edges_and_only_them():
    pts = np.array([[0, 0, 1.0], [0.25, 0.25, 1.0], [0.1, 0.3, 2.0]])
    # 0 at the centre (2.5, 2.5), 1 at the corner (3, 3): ambiguous pixels are those it may touch
    amb = reference.ambiguous_points(pts, PIN, 5, 5)
    want = np.zeros((5, 5), bool)
    want[2:4, 2:4] = True
    np.testing.assert_array_equal(amb, want)
    # a tiny shift off the corner is still within EDGE_EPS, a larger one is not
    eps = reference.points.EDGE_EPS
    p = np.array([[0.25 + 0.1 * eps, 0.25 + 0.1 * eps, 1.0]])
    assert reference.ambiguous_points(p, PIN, 5, 5).sum() == 4
    p = np.array([[0.25 + 10 * eps, 0.25 + 10 * eps, 1.0]])
    assert reference.ambiguous_points(p, PIN, 5, 5).sum() == 0


def test_ambiguity_of_splat_circle_and_clip_bounds():
    p = np.array([[0, 0, 1.0]])
    amb = reference.ambiguous_points(p, PIN, 5, 5, radius=1.0)
    # the four pixels at exactly distance 1 sit on the circle
    assert amb.sum() == 4 and amb[1, 2] and amb[3, 2] and amb[2, 1] and amb[2, 3]
    assert not reference.ambiguous_points(p, PIN, 5, 5, radius=1.2).any()
    assert reference.ambiguous_points(p, PIN, 5, 5, near=1.0).sum() == 1
    assert not reference.ambiguous_points(p, PIN, 5, 5, near=0.9).any()


def test_ambiguity_of_depth_order():
    # exact equal depths are a deterministic tie: not ambiguous
    pts = np.array([[0, 0, 1.0], [0.1, 0.1, 1.0]])
    assert not reference.ambiguous_points(pts, PIN, 5, 5).any()
    # a depth that rounds to float32 right at a midpoint between two float32 values is
    f = np.float32(1.5)
    mid = (float(f) + float(np.nextafter(f, np.float32(2)))) / 2
    cam = ck.Orthographic(principal_point=(2.5, 2.5))
    pts = np.array([[0, 0, mid], [0, 0, float(np.nextafter(f, np.float32(2)))]])
    assert reference.ambiguous_points(pts, cam, 5, 5)[2, 2]
    pts = np.array([[0, 0, 1.0], [0, 0, 1.0 + 1e-3]])
    assert not reference.ambiguous_points(pts, cam, 5, 5).any()
    # ... but only when the pair competes for the kept slots
    pts = np.array([[0, 0, 0.5], [0, 0, mid], [0, 0, float(np.nextafter(f, np.float32(2)))]])
    assert not reference.ambiguous_points(pts, cam, 5, 5, k=1).any()
    assert reference.ambiguous_points(pts, cam, 5, 5, k=2)[2, 2]


def test_ambiguity_is_rare_for_random_clouds():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, (2000, 3)) + [0, 0, 3]
    cam = ck.Pinhole.from_intrinsics(f=40, cx=20, cy=15)
    amb = reference.ambiguous_points(pts, cam, 40, 30)
    assert amb.sum() <= 2
