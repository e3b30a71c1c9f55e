"""The ray casters' BVH (``camkernels.bvh``): the tree's invariants on random and degenerate
boxes, the depth limit the traversal stack relies on, and exact ray casts through trees at that
limit and through axis-parallel rays."""

import functools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import camkernels as ck
from camkernels import bvh, reference

from _impls import DEVICES


def subtree(tree: bvh.BoxTree, ref: int, count: int, lo, hi, seen, depth: int = 0):
    """Box of a child (checked against the boxes of its items) and the items' visit counts."""
    if count > 0:
        items = tree.order[ref:ref + count]
        seen[items] += 1
        return lo[items].min(0), hi[items].max(0)
    assert 0 <= ref < len(tree.boxes) and depth <= tree.depth
    l0, h0 = subtree(tree, tree.links[ref, 0], tree.links[ref, 2], lo, hi, seen, depth + 1)
    l1, h1 = subtree(tree, tree.links[ref, 1], tree.links[ref, 3], lo, hi, seen, depth + 1)
    np.testing.assert_array_equal(tree.boxes[ref], np.concatenate([l0, h0, l1, h1]))
    return np.minimum(l0, l1), np.maximum(h0, h1)


def check_tree(tree: bvh.BoxTree, lo, hi, leaf_max=bvh.LEAF_MAX, max_depth=bvh.STACK - 1):
    n = len(lo)
    assert tree.boxes.dtype == np.float32 and tree.links.dtype == np.int32
    assert tree.boxes.shape == (len(tree.links), 12) and tree.links.shape[1] == 4
    assert sorted(tree.order.tolist()) == list(range(n))
    assert tree.depth <= max_depth - 1 < bvh.STACK
    seen = np.zeros(n, int)
    subtree(tree, 0, 0, lo, hi, seen)
    # every item in exactly one leaf (a lone item: both children of the root)
    assert (seen == (2 if n == 1 else 1)).all()
    counts = tree.links[:, 2:].ravel()
    assert (counts >= 0).all()
    if tree.depth < max_depth - 1:  # no node at the depth limit: leaves within leaf_max
        assert counts.max() <= max(leaf_max, 1)


@st.composite
def boxes(draw):
    n = draw(st.integers(1, 300))
    seed = draw(st.integers(0, 2**32 - 1))
    kind = draw(st.sampled_from(["uniform", "clustered", "coincident", "flat", "huge", "exponential"]))
    rng = np.random.default_rng(seed)
    c = rng.uniform(-1, 1, (n, 3))
    if kind == "clustered":
        c = rng.choice(rng.uniform(-1, 1, (3, 3)), n) + rng.normal(0, 1e-6, (n, 3))
    elif kind == "coincident":
        c[:] = c[0]
    elif kind == "flat":
        c[:, 2] = 0.25
    elif kind == "huge":
        c *= 1e30
    elif kind == "exponential":
        c = np.column_stack([2.0 ** -np.arange(n), np.zeros(n), np.zeros(n)])
    r = np.abs(rng.normal(0, 0.01, (n, 3))) * np.abs(c).max(initial=1.0)
    return (c - r).astype(np.float32), (c + r).astype(np.float32)


@given(b=boxes(), leaf_max=st.integers(1, 8))
def test_tree_invariants(b, leaf_max):
    lo, hi = np.minimum(*b), np.maximum(*b)
    tree = bvh.build(lo, hi, leaf_max=leaf_max)
    check_tree(tree, lo, hi, leaf_max)
    again = bvh.build(lo, hi, leaf_max=leaf_max)  # deterministic
    assert all(np.array_equal(getattr(tree, f), getattr(again, f)) for f in ("boxes", "links", "order"))


@given(b=boxes(), max_depth=st.integers(1, 6))
def test_depth_limit_makes_larger_leaves(b, max_depth):
    lo, hi = np.minimum(*b), np.maximum(*b)
    tree = bvh.build(lo, hi, max_depth=max_depth)
    check_tree(tree, lo, hi, max_depth=max_depth)


def test_exponentially_spaced_boxes_reach_the_depth_limit():
    """Centroids at 1.5^-i: each split peels off a few boxes, so the tree hits the limit the
    traversal stack relies on and the rest goes into larger leaves."""
    x = 1.5 ** -np.arange(200)
    c = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)]).astype(np.float32)
    tree = bvh.build(c, c, leaf_max=1)
    check_tree(tree, c, c, leaf_max=1)
    assert tree.depth == bvh.STACK - 2 and tree.links[:, 2:].max() > 1


@pytest.mark.parametrize("bad", [np.zeros((0, 3)), np.zeros((4, 2)), np.full((2, 3), np.nan)])
def test_bad_boxes(bad):
    with pytest.raises(ValueError, match="lower, upper"):
        bvh.build(bad, bad)
    with pytest.raises(ValueError, match="lower <= upper"):
        bvh.build(np.ones((2, 3)), np.zeros((2, 3)))
    for depth in (0, bvh.STACK):
        with pytest.raises(ValueError, match="max_depth"):
            bvh.build(np.zeros((2, 3)), np.ones((2, 3)), max_depth=depth)


def test_infinite_bounds_and_far_outliers():
    """Boxes of faces beyond the float32 range (infinite bounds) are allowed, and one far box
    does not spoil the tree of the others (the costs are estimated per segment)."""
    rng = np.random.default_rng(3)
    c = rng.uniform(-1, 1, (5000, 3)).astype(np.float32)
    lo, hi = c - np.float32(1e-3), c + np.float32(1e-3)
    plain = bvh.build(lo, hi)
    far_lo = np.vstack([lo, [[1e15, 1e15, 1e15]]]).astype(np.float32)
    far_hi = np.vstack([hi, [[1e15 + 1e9, 1e15, 1e15]]]).astype(np.float32)
    tree = bvh.build(far_lo, far_hi)
    check_tree(tree, far_lo, far_hi)
    assert tree.depth <= plain.depth + 2 and tree.links[:, 2:].max() <= bvh.LEAF_MAX
    inf_lo = np.vstack([lo, [[-np.inf, 0, 0]]]).astype(np.float32)
    inf_hi = np.vstack([hi, [[np.inf, 1, 1]]]).astype(np.float32)
    tree = bvh.build(inf_lo, inf_hi)
    check_tree(tree, inf_lo, inf_hi)
    assert np.isinf(tree.boxes).any() and np.isfinite(tree.boxes[1:]).sum() > 0


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("max_depth", [1, 3])
def test_ray_caster_exact_on_trees_at_the_depth_limit(device, max_depth, monkeypatch):
    """A shallow tree puts many faces in each leaf: the caster still finds the exact owner."""
    monkeypatch.setattr(ck.mesh._bvh, "build", functools.partial(bvh.build, max_depth=max_depth))
    V, F = ck.scenes.default_mesh()
    covered = 0
    for name, cam in ck.scenes.default_cameras(40, 30).items():
        if cam.world_dim != 3 or name == "ParaPerspective":
            continue
        got = ck.render_mesh(V, F, cam, 40, 30, method="raycast", device=device)
        want = reference.render_mesh(V, F, cam, 40, 30)
        ok = ~reference.ambiguous_mesh(V, F, cam, 40, 30)
        np.testing.assert_array_equal(got.face[ok], want.face[ok])
        covered += (want.face >= 0).sum()
    assert covered > 2000


@pytest.mark.parametrize("device", DEVICES)
def test_axis_parallel_rays_on_box_faces(device):
    """An orthographic camera looking along +z through a grid whose face boxes start and end
    exactly on the rays' x and y (direction components exactly 0)."""
    cam = ck.Orthographic(principal_point=(0.0, 0.0))  # pixel centre (c + 0.5, r + 0.5): the ray x, y
    n = 12
    xs = np.arange(n + 1) * 0.5
    X, Y = np.meshgrid(xs, xs)
    Z = 3.0 + 0.1 * np.sin(X + 2 * Y)
    V = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)).ravel()
    F = np.concatenate([np.column_stack([a, a + 1, a + n + 2]), np.column_stack([a, a + n + 2, a + n + 1])])
    got = ck.render_mesh(V, F, cam, 6, 6, method="raycast", device=device)
    want = reference.render_mesh(V, F, cam, 6, 6)
    ok = ~reference.ambiguous_mesh(V, F, cam, 6, 6)
    np.testing.assert_array_equal(got.face[ok], want.face[ok])
    np.testing.assert_array_equal(got.depth[ok], want.depth[ok])
    assert (got.face >= 0).all()


@pytest.mark.parametrize("device", DEVICES)
def test_ray_caster_faces_beyond_float32_and_huge_ray_directions(device):
    """A ground plane with vertices at +-1e39 (finite float64, infinite float32 box bounds), and
    a pinhole with f = 1e-160 (|direction| ~ 1e160: its length must not overflow)."""
    R, t = ck.geometry.look_at([0, -1.0, 0], [0, -0.8, 5.0])
    cams = [ck.Pinhole.from_intrinsics(f=30, cx=20, cy=15, R=R, t=t)]
    S = 1e39
    meshes = [(np.array([[-S, 0.0, -S], [S, 0.0, -S], [0.0, 0.0, S], [-0.5, -3.0, -1.0],
                         [1.5, -3.0, -1.0], [0.5, 3.0, 4.0]]), np.array([[0, 1, 2], [3, 4, 5]]))]
    f = 1e-160
    cams.append(ck.Pinhole.from_intrinsics(f=f, cx=20.0, cy=15.0, R=np.eye(3), t=[0.0, 0.0, 0.0]))
    meshes.append((np.array([[-1e3, -1e3, f], [1e3, -1e3, f], [1e3, 1e3, 2 * f], [-1e3, 1e3, 2 * f]]),
                   np.array([[0, 1, 2], [0, 2, 3]])))
    for cam, (V, F) in zip(cams, meshes):
        got = ck.render_mesh(V, F, cam, 40, 30, method="raycast", device=device)
        want = reference.render_mesh(V, F, cam, 40, 30)
        ok = ~reference.ambiguous_mesh(V, F, cam, 40, 30)
        assert (want.face[ok] >= 0).sum() > 150
        np.testing.assert_array_equal(got.face[ok], want.face[ok])
        np.testing.assert_array_equal(got.depth[ok], want.depth[ok])
