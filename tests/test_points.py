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
#
# Every expected index and depth below is worked out by hand in the comments (pixel (col, row)
# covers [col, col+1) x [row, row+1), centre (col + 0.5, row + 0.5); a splat of radius r covers
# the pixels whose centre is within r of the projection; ties in float32 depth go to the lower
# index). Keys are (row, col). Depths are the literal float32 values the buffers must hold.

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

# Orthographic, R = I, t = 0, offset (2.5, 2.5): u = X + 2.5, v = Y + 2.5, depth Z (any sign).
ORTHO = ck.Orthographic(principal_point=(2.5, 2.5))
ORTHO_POINTS = np.array([
    [0, 0, 1.0],          # 0 -> (2.5, 2.5) pixel (2, 2), depth 1
    [0, 0, -3.0],         # 1 -> (2, 2), depth -3: negative depths are imaged and nearer
    [0.25, -0.25, -3.0],  # 2 -> (2.75, 2.25) pixel (2, 2), depth -3: tie with 1, 1 wins
    [2.6, 0, 0.0],        # 3 -> u = 5.1: off-image (right)
    [-2.6, 0, 0.0],       # 4 -> u = -0.1: off-image (left)
    [0, 2.5, 5.0],        # 5 -> v = 5.0: the bottom border is outside
    [1.5, -2.5, 2.0],     # 6 -> (4.0, 0.0) pixel (row 0, col 4), depth 2
    [1.5, -2.5, 2.0],     # 7 duplicate of 6: tie, 6 wins
    [-1, 1, -0.5],        # 8 -> (1.5, 3.5) pixel (row 3, col 1), depth -0.5
])

# Scaled orthographic k = 2, offset (2.5, 2.5): u = 2 X + 2.5, v = 2 Y + 2.5, depth Z.
SORTHO = ck.ScaledOrthographic(k=2.0, principal_point=(2.5, 2.5))
SORTHO_POINTS = np.array([
    [0, 0, 2.0],          # 0 -> (2.5, 2.5) pixel (2, 2), depth 2
    [0.1, 0.1, -1.5],     # 1 -> (2.7, 2.7) pixel (2, 2), depth -1.5
    [-0.1, 0.2, -1.5],    # 2 -> (2.3, 2.9) pixel (2, 2), depth -1.5: tie with 1
    [1.3, 0, 0.0],        # 3 -> u = 5.1: off-image
    [0, -1.3, 0.0],       # 4 -> v = -0.1: off-image
    [-1.25, -1.25, 0.5],  # 5 -> (0, 0) exactly: pixel (0, 0), depth 0.5
    [0.75, -0.75, -7.0],  # 6 -> (4.0, 1.0) pixel (row 1, col 4), depth -7
])

# Weak perspective with a pose: R maps (X, Y, Z) to camera (Y, Z, X), t = (0.5, -1, 1.5),
# alpha = (2, 0.5), offset (2.5, 2.5): u = 2 (Y + 0.5) + 2.5 = 2 Y + 3.5,
# v = 0.5 (Z - 1) + 2.5 = 0.5 Z + 2, depth = X + 1.5 (the camera z, not scaled by alpha).
WEAK = ck.WeakPerspective(np.array([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]]), [0.5, -1.0, 1.5],
                          2.0, 0.5, principal_point=(2.5, 2.5))
WEAK_POINTS = np.array([
    [0, -0.5, 1.0],      # 0 -> (2.5, 2.5) pixel (2, 2), depth 1.5
    [-4.0, -0.25, 0.0],  # 1 -> (3.0, 2.0) pixel (2, 3), depth -2.5
    [-4.0, 0.0, 0.5],    # 2 -> (3.5, 2.25) pixel (2, 3), depth -2.5: tie with 1
    [2.0, 0.0, 1.0],     # 3 -> (3.5, 2.5) pixel (2, 3), depth 3.5
    [0, 0.8, 0.0],       # 4 -> u = 5.1: off-image
    [0, 0, 6.0],         # 5 -> v = 5.0: off-image (bottom border)
    [0, -1.75, -4.0],    # 6 -> (0, 0) pixel (0, 0), depth 1.5
    [-1.5, 0.0, 0.0],    # 7 -> (3.5, 2.0) pixel (2, 3), depth 0
])

# Raw affine matrix with skew, scaled by 2, depth_offset 0.5: P / 2 = [[2, 0, 1, 2.5],
# [0, 0, 1, 2.5], [0, 0, 0, 1]]: u = 2 X + Z + 2.5, v = Z + 2.5. Decomposition: r2 = (0, 0, 1),
# r1 = (1, 0, 0), r3 = r1 x r2 = (0, -1, 0), so depth = 0.5 - Y.
AFF = ck.AffineCamera(np.array([[4.0, 0, 2, 5], [0, 0, 2, 5], [0, 0, 0, 2]]), depth_offset=0.5)
AFF_POINTS = np.array([
    [0, 0, 0.0],          # 0 -> (2.5, 2.5) pixel (2, 2), depth 0.5
    [0, 3.0, 0.0],        # 1 -> (2.5, 2.5) pixel (2, 2), depth -2.5
    [0.25, 3.0, -0.25],   # 2 -> (2.75, 2.25) pixel (2, 2), depth -2.5: tie with 1
    [1.5, 0, -1.0],       # 3 -> (4.5, 1.5) pixel (1, 4), depth 0.5
    [1.0, 0, 0.5],        # 4 -> u = 5.0: off-image (right border)
    [0, 0, -2.6],         # 5 -> (-0.1, -0.1): off-image
    [-0.75, -4.0, -1.0],  # 6 -> (0.0, 1.5) pixel (1, 0), depth 4.5
    [0, 1.0, 0.0],        # 7 -> (2.5, 2.5) pixel (2, 2), depth -0.5
])

# Non-affine camera at infinity: M = [[1, 0, 0], [0, 4, 3], [0.25, 0, 0]] (rank 2), p4 =
# (2.5, 2.5, 1): w = X / 4 + 1, u = (X + 2.5) / w, v = (4 Y + 3 Z + 2.5) / w, imaged iff w != 0
# (w < 0 included). M d = 0 for d = m1 x m2 / |m1 x m2| = (0, -3, 4) / 5: depth = (4 Z - 3 Y) / 5,
# any sign (an unnormalised d would give 5x these depths).
INF_CAM = ck.ProjectiveCamera(np.array([[1.0, 0, 0, 2.5], [0, 4, 3, 2.5], [0.25, 0, 0, 1]]))
INF_POINTS = np.array([
    [0, 0, 0.0],           # 0 -> w 1, (2.5, 2.5) pixel (2, 2), depth 0
    [0, -3.0, 4.0],        # 1 -> w 1, (2.5, 2.5) pixel (2, 2), depth 5
    [0, 3.0, -4.0],        # 2 -> w 1, (2.5, 2.5) pixel (2, 2), depth -5
    [0.4, 3.0, -4.0],      # 3 -> w 1.1, (2.636, 2.273) pixel (2, 2), depth -5: tie with 2
    [-4.0, 0, 0.0],        # 4 -> w = 0: not imaged
    [-12.0, -1.875, 0.0],  # 5 -> w = -2 < 0, (-9.5 / -2, -5 / -2) = (4.75, 2.5) pixel (2, 4), depth 1.125
    [2.0, 2.0, 0.0],       # 6 -> w 1.5, (3.0, 7.0): off-image (bottom)
    [-8.0, 0, 0.0],        # 7 -> w = -1, u = 5.5: off-image
    [-2.5, -0.625, 0.0],   # 8 -> w 0.375, (0, 0) pixel (0, 0), depth 0.375
    [0, -3.0, 4.0],        # 9 duplicate of 1: depth 5, tie
])

# Para-perspective, K = [[2, 0, 2.5], [0, 2, 2.5], [0, 0, 1]], t = (0, 0, 0.5), zbar = 2:
# z = Z + 0.5, g = (4 - z) / 4, u = 2 X g + 2.5, v = 2 Y g + 2.5; imaged iff 0 < z < 4.
PARA = ck.ParaPerspective(np.array([[2.0, 0, 2.5], [0, 2.0, 2.5], [0, 0, 1]]), t=[0, 0, 0.5], zbar=2.0)
PARA_POINTS = np.array([
    [0, 0, 1.5],        # 0 -> z 2, (2.5, 2.5) pixel (2, 2), depth 2
    [1, 1, 1.5],        # 1 -> z 2, g 0.5, (3.5, 3.5) pixel (3, 3), depth 2
    [0.5, 0.5, 1.5],    # 2 -> z 2, (3.0, 3.0) pixel (3, 3), depth 2: tie with 1
    [0, 0, -0.5],       # 3 -> z = 0: not imaged
    [0, 0, -1.5],       # 4 -> z = -1: behind the camera
    [0, 0, 3.5],        # 5 -> z = 4 = 2 zbar: not imaged (the fold)
    [2, 0, -0.25],      # 6 -> z 0.25, g 0.9375, u = 6.25: off-image
    [-5, -5, 2.5],      # 7 -> z 3, g 0.25, (0, 0) pixel (0, 0), depth 3
    [0, 0, 0.5],        # 8 -> z 1, (2.5, 2.5) pixel (2, 2), depth 1
    [0.1, 0, 3.4],      # 9 -> z 3.9, g 0.025, (2.505, 2.5) pixel (2, 2), depth 3.9
])

# Linear pushbroom P = [[1, 0, 0, 2.5], [0, 2, 0, 0], [1, 0, 2, 0]]: m3 = (1, 0, 2) has the part
# (0, 0, 2) orthogonal to m1, so rows 2-3 are divided by 2: u = X + 2.5, w = X / 2 + Z (the
# depth), v = Y / w; imaged iff w > 0.
PUSH = ck.LinearPushbroom(np.array([[1.0, 0, 0, 2.5], [0, 2, 0, 0], [1, 0, 2, 0]]))
PUSH_POINTS = np.array([
    [0, 2.5, 1.0],       # 0 -> w 1, (2.5, 2.5) pixel (2, 2), depth 1
    [0, 5.0, 2.0],       # 1 -> w 2, (2.5, 2.5) pixel (2, 2), depth 2
    [0.5, 3.375, 1.25],  # 2 -> w 1.5, (3.0, 2.25) pixel (2, 3), depth 1.5
    [1.0, 3.0, 1.0],     # 3 -> w 1.5, (3.5, 2.0) pixel (2, 3), depth 1.5: tie with 2
    [0, 0, -1.0],        # 4 -> w = -1: behind
    [1, 1, -0.5],        # 5 -> w = 0: on the sensor's principal plane, not imaged
    [-2.5, 0, 3.25],     # 6 -> w 2, (0, 0) pixel (0, 0), depth 2
    [2.6, 0, 1.0],       # 7 -> u = 5.1: off-image
    [0, 6.0, 1.0],       # 8 -> v = 6: off-image
    [0, -2.0, -1.0],     # 9 -> w = -1: behind (v would be 2)
])

GOLDENS = {
    "pinhole": (PIN, PIN_POINTS, {},
                {(2, 2): [0], (2, 4): [2], (0, 0): [6], (3, 3): [9], (3, 1): [10]},
                {(2, 2): [1.0], (2, 4): [1.0], (0, 0): [1.0], (3, 3): [1.0], (3, 1): [1.0]}),
    "pinhole k=3": (PIN, PIN_POINTS, {"k": 3},
                    {(2, 2): [0, 1], (2, 4): [2], (0, 0): [6], (3, 3): [9, 8], (3, 1): [10, 11, 12]},
                    {(2, 2): [1.0, 2.0], (2, 4): [1.0], (0, 0): [1.0], (3, 3): [1.0, 2.0],
                     (3, 1): [1.0, 1.0, 2.0]}),
    "pinhole near/far": (PIN, PIN_POINTS, {"near": 1.5, "far": 2.0},
                         {(2, 2): [1], (3, 3): [8], (3, 1): [12]},
                         {(2, 2): [2.0], (3, 3): [2.0], (3, 1): [2.0]}),
    "pinhole radius 1": (PIN, np.array([[0, 0, 1.0]]), {"radius": 1.0},
                         {(2, 2): [0], (1, 2): [0], (3, 2): [0], (2, 1): [0], (2, 3): [0]},
                         {(2, 2): [1.0], (1, 2): [1.0], (3, 2): [1.0], (2, 1): [1.0], (2, 3): [1.0]}),
    "pinhole radius 1.5": (PIN, np.array([[0, 0, 1.0]]), {"radius": 1.5},
                           {(r, c): [0] for r in (1, 2, 3) for c in (1, 2, 3)},
                           {(r, c): [1.0] for r in (1, 2, 3) for c in (1, 2, 3)}),
    "pinhole radius off-image": (PIN, np.array([[-1.5, 0, 1.0], [0.5, 0, 1.0]]),
                                 {"radius": 1.0, "k": 2},
                                 # point 0 at (-0.5, 2.5) reaches the centre (0.5, 2.5);
                                 # point 1 at (3.5, 2.5) covers a plus around (2, 3)
                                 {(2, 0): [0], (2, 3): [1], (1, 3): [1], (3, 3): [1],
                                  (2, 2): [1], (2, 4): [1]},
                                 {(2, 0): [1.0], (2, 3): [1.0], (1, 3): [1.0], (3, 3): [1.0],
                                  (2, 2): [1.0], (2, 4): [1.0]}),
    "pinhole radius tie": (PIN, np.array([[0.5, 0, 1.0], [0, 0, 1.0]]), {"radius": 1.0},
                           # both cover (2, 2) and (2, 3) at depth 1: index 0 wins
                           {(2, 3): [0], (1, 3): [0], (3, 3): [0], (2, 4): [0],
                            (2, 2): [0], (1, 2): [1], (3, 2): [1], (2, 1): [1]},
                           {(2, 3): [1.0], (1, 3): [1.0], (3, 3): [1.0], (2, 4): [1.0],
                            (2, 2): [1.0], (1, 2): [1.0], (3, 2): [1.0], (2, 1): [1.0]}),
    # orthographic: 0 -> (2.5, 2.5) d 1; 1 -> (2.5, 2.5) d -3; 2 -> (4.4, 4.4) d 0; 3 -> (0, 0) d 7
    "orthographic": (ORTHO,
                     np.array([[0, 0, 1.0], [0, 0, -3.0], [1.9, 1.9, 0.0], [-2.5, -2.5, 7.0]]), {},
                     {(2, 2): [1], (4, 4): [2], (0, 0): [3]},
                     {(2, 2): [-3.0], (4, 4): [0.0], (0, 0): [7.0]}),
    "orthographic near": (ORTHO, np.array([[0, 0, 1.0], [0, 0, -3.0]]), {"near": -1.0},
                          {(2, 2): [0]}, {(2, 2): [1.0]}),
    "orthographic ties/off-image": (ORTHO, ORTHO_POINTS, {},
                                    {(2, 2): [1], (0, 4): [6], (3, 1): [8]},
                                    {(2, 2): [-3.0], (0, 4): [2.0], (3, 1): [-0.5]}),
    "orthographic ties k=2": (ORTHO, ORTHO_POINTS, {"k": 2},
                              # (2, 2) holds 1, 2 (depth -3) and 0 (depth 1): the two nearest
                              {(2, 2): [1, 2], (0, 4): [6, 7], (3, 1): [8]},
                              {(2, 2): [-3.0, -3.0], (0, 4): [2.0, 2.0], (3, 1): [-0.5]}),
    "orthographic near -0.5": (ORTHO, ORTHO_POINTS, {"near": -0.5},
                               # 1 and 2 (depth -3) clipped, 8 at the inclusive bound kept
                               {(2, 2): [0], (0, 4): [6], (3, 1): [8]},
                               {(2, 2): [1.0], (0, 4): [2.0], (3, 1): [-0.5]}),
    "orthographic radius 1": (ORTHO, np.array([[-2.0, -2.0, 1.0], [1.0, 1.0, -2.0], [1.0, 0.0, 3.0]]),
                              {"radius": 1.0},
                              # 0 at (0.5, 0.5): (0,0), (0,1), (1,0), the rest off-image;
                              # 1 at (3.5, 3.5) d -2: its plus; 2 at (3.5, 2.5) d 3: its plus
                              # but (2, 3) and (3, 3), which 1 (nearer) owns
                              {(0, 0): [0], (0, 1): [0], (1, 0): [0],
                               (3, 3): [1], (2, 3): [1], (4, 3): [1], (3, 2): [1], (3, 4): [1],
                               (1, 3): [2], (2, 2): [2], (2, 4): [2]},
                              {(0, 0): [1.0], (0, 1): [1.0], (1, 0): [1.0],
                               (3, 3): [-2.0], (2, 3): [-2.0], (4, 3): [-2.0], (3, 2): [-2.0],
                               (3, 4): [-2.0], (1, 3): [3.0], (2, 2): [3.0], (2, 4): [3.0]}),
    "scaled orthographic": (SORTHO, np.array([[0.5, -0.5, 4.0], [1.0, 1.0, 1.0]]), {},
                            {(1, 3): [0], (4, 4): [1]}, {(1, 3): [4.0], (4, 4): [1.0]}),
    "scaled orthographic ties/off-image": (SORTHO, SORTHO_POINTS, {"k": 3},
                                           {(2, 2): [1, 2, 0], (0, 0): [5], (1, 4): [6]},
                                           {(2, 2): [-1.5, -1.5, 2.0], (0, 0): [0.5], (1, 4): [-7.0]}),
    "scaled orthographic k=1": (SORTHO, SORTHO_POINTS, {},
                                {(2, 2): [1], (0, 0): [5], (1, 4): [6]},
                                {(2, 2): [-1.5], (0, 0): [0.5], (1, 4): [-7.0]}),
    "scaled orthographic near/far": (SORTHO, SORTHO_POINTS, {"near": 0.0, "far": 2.0},
                                     # negative depths clipped; 0 at the inclusive far bound
                                     {(2, 2): [0], (0, 0): [5]}, {(2, 2): [2.0], (0, 0): [0.5]}),
    "scaled orthographic radius 1.5": (SORTHO, np.array([[0, 0, -2.5], [1.0, 1.0, -2.5]]),
                                       {"radius": 1.5},
                                       # 0 at (2.5, 2.5) and 1 at (4.5, 4.5) cover 3x3 blocks;
                                       # they tie on (3, 3): 0 wins
                                       {**{(r, c): [0] for r in (1, 2, 3) for c in (1, 2, 3)},
                                        (3, 4): [1], (4, 3): [1], (4, 4): [1]},
                                       {**{(r, c): [-2.5] for r in (1, 2, 3) for c in (1, 2, 3)},
                                        (3, 4): [-2.5], (4, 3): [-2.5], (4, 4): [-2.5]}),
    "weak perspective": (ck.WeakPerspective(alpha_x=2.0, alpha_y=0.5, principal_point=(2.5, 2.5)),
                         np.array([[1.0, 2.0, 4.0], [-1.0, -4.0, 1.0]]), {},
                         {(3, 4): [0], (0, 0): [1]}, {(3, 4): [4.0], (0, 0): [1.0]}),
    "weak perspective pose, ties/off-image": (WEAK, WEAK_POINTS, {"k": 3},
                                              {(2, 2): [0], (2, 3): [1, 2, 7], (0, 0): [6]},
                                              {(2, 2): [1.5], (2, 3): [-2.5, -2.5, 0.0],
                                               (0, 0): [1.5]}),
    "weak perspective pose k=1": (WEAK, WEAK_POINTS, {},
                                  {(2, 2): [0], (2, 3): [1], (0, 0): [6]},
                                  {(2, 2): [1.5], (2, 3): [-2.5], (0, 0): [1.5]}),
    "weak perspective pose near 0": (WEAK, WEAK_POINTS, {"near": 0.0},
                                     # 1, 2 (depth -2.5) clipped; 7 at depth 0 kept (inclusive)
                                     {(2, 2): [0], (2, 3): [7], (0, 0): [6]},
                                     {(2, 2): [1.5], (2, 3): [0.0], (0, 0): [1.5]}),
    "weak perspective radius 1": (WEAK, np.array([[0, -0.5, 1.0], [-1.0, 0.25, 1.0]]),
                                  {"radius": 1.0},
                                  # 0 at (2.5, 2.5) d 1.5: plus around (2, 2); 1 at (4.0, 2.5)
                                  # d 0.5 reaches the centres (3.5, 2.5) and (4.5, 2.5) only
                                  # and takes (2, 3) from 0
                                  {(2, 2): [0], (1, 2): [0], (3, 2): [0], (2, 1): [0],
                                   (2, 3): [1], (2, 4): [1]},
                                  {(2, 2): [1.5], (1, 2): [1.5], (3, 2): [1.5], (2, 1): [1.5],
                                   (2, 3): [0.5], (2, 4): [0.5]}),
    "affine": (ck.AffineCamera(np.array([[1.0, 1.0, 0.0, 2.5], [0.0, 1.0, 0.0, 2.5], [0, 0, 0, 1]])),
               np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]), {},
               # u = x + y + 2.5, v = y + 2.5; r3 = (0, 0, 1): depth Z = 0
               {(3, 4): [0], (3, 2): [1]}, {(3, 4): [0.0], (3, 2): [0.0]}),
    "affine raw, ties/off-image": (AFF, AFF_POINTS, {"k": 3},
                                   {(2, 2): [1, 2, 7], (1, 4): [3], (1, 0): [6]},
                                   {(2, 2): [-2.5, -2.5, -0.5], (1, 4): [0.5], (1, 0): [4.5]}),
    "affine raw k=1": (AFF, AFF_POINTS, {},
                       {(2, 2): [1], (1, 4): [3], (1, 0): [6]},
                       {(2, 2): [-2.5], (1, 4): [0.5], (1, 0): [4.5]}),
    "affine raw near/far": (AFF, AFF_POINTS, {"near": -0.5, "far": 4.0},
                            # 1, 2 (depth -2.5) and 6 (4.5) clipped; 7 (-0.5) beats 0 (0.5)
                            {(2, 2): [7], (1, 4): [3]}, {(2, 2): [-0.5], (1, 4): [0.5]}),
    "affine raw radius 1": (AFF, np.array([[0, 0, 0.0], [0.5, 1.0, 0.0]]), {"radius": 1.0},
                            # 0 at (2.5, 2.5) d 0.5, 1 at (3.5, 2.5) d -0.5: 1 takes the
                            # shared (2, 2) and (2, 3)
                            {(1, 2): [0], (3, 2): [0], (2, 1): [0],
                             (2, 2): [1], (2, 3): [1], (1, 3): [1], (3, 3): [1], (2, 4): [1]},
                            {(1, 2): [0.5], (3, 2): [0.5], (2, 1): [0.5],
                             (2, 2): [-0.5], (2, 3): [-0.5], (1, 3): [-0.5], (3, 3): [-0.5],
                             (2, 4): [-0.5]}),
    "at infinity": (ck.ProjectiveCamera(np.array([[1.0, 0, 0, 2.5], [0, 1.0, 0, 2.5], [0.25, 0, 0, 1]])),
                    np.array([[0, 0, 3.0], [1, 0, 5.0], [-4, 0, 0.0], [-2, 0, 0.0], [2, 1, 0.0],
                              [0, 0, -2.0]]), {},
                    # w = 0.25 x + 1; depth = z: 0 -> (2.5, 2.5) d 3; 1 -> (2.8, 2.0) d 5;
                    # 2: w = 0; 3 -> (1, 5) off; 4 -> (3, 2.33) d 0; 5 -> (2.5, 2.5) d -2
                    {(2, 2): [5], (2, 3): [4]}, {(2, 2): [-2.0], (2, 3): [0.0]}),
    "at infinity ties, w <= 0": (INF_CAM, INF_POINTS, {"k": 3},
                                 # (2, 2): 2, 3 (-5), 0 (0), 1, 9 (5)
                                 {(2, 2): [2, 3, 0], (2, 4): [5], (0, 0): [8]},
                                 {(2, 2): [-5.0, -5.0, 0.0], (2, 4): [1.125], (0, 0): [0.375]}),
    "at infinity k=1": (INF_CAM, INF_POINTS, {},
                        {(2, 2): [2], (2, 4): [5], (0, 0): [8]},
                        {(2, 2): [-5.0], (2, 4): [1.125], (0, 0): [0.375]}),
    "at infinity near/far": (INF_CAM, INF_POINTS, {"near": 0.0, "far": 5.0, "k": 3},
                             # both bounds inclusive: 0 (0), then the tie 1, 9 at 5
                             {(2, 2): [0, 1, 9], (2, 4): [5], (0, 0): [8]},
                             {(2, 2): [0.0, 5.0, 5.0], (2, 4): [1.125], (0, 0): [0.375]}),
    "at infinity radius 1": (INF_CAM, np.array([[0, 0, 0.0], [-2.0, -0.5, 0.0]]), {"radius": 1.0},
                             # 0 at (2.5, 2.5) d 0: a plus; 1: w 0.5, (0.5 / 0.5, 0.5 / 0.5) =
                             # (1, 1), depth 0.3: the four centres at distance 0.71
                             {(2, 2): [0], (1, 2): [0], (3, 2): [0], (2, 1): [0], (2, 3): [0],
                              (0, 0): [1], (0, 1): [1], (1, 0): [1], (1, 1): [1]},
                             {(2, 2): [0.0], (1, 2): [0.0], (3, 2): [0.0], (2, 1): [0.0],
                              (2, 3): [0.0], (0, 0): [0.3], (0, 1): [0.3], (1, 0): [0.3],
                              (1, 1): [0.3]}),
    "paraperspective": (ck.ParaPerspective(np.array([[2.0, 0, 2.5], [0, 2.0, 2.5], [0, 0, 1]]), zbar=2.0),
                        np.array([[1, 0, 2.0], [1, 0, 3.0], [0, 0, 4.0], [1, 1, 1.0], [0, 0, -1.0],
                                  [-2, 0, 3.0]]), {},
                        # g = (4 - z) / 4: 0 -> (3.5, 2.5); 1 -> (3.0, 2.5); 3 -> (4, 4); 5 -> (1.5, 2.5)
                        {(2, 3): [0], (4, 4): [3], (2, 1): [5]},
                        {(2, 3): [2.0], (4, 4): [1.0], (2, 1): [3.0]}),
    "paraperspective pose, ties": (PARA, PARA_POINTS, {"k": 3},
                                   {(2, 2): [8, 0, 9], (3, 3): [1, 2], (0, 0): [7]},
                                   {(2, 2): [1.0, 2.0, 3.9], (3, 3): [2.0, 2.0], (0, 0): [3.0]}),
    "paraperspective pose k=1": (PARA, PARA_POINTS, {},
                                 {(2, 2): [8], (3, 3): [1], (0, 0): [7]},
                                 {(2, 2): [1.0], (3, 3): [2.0], (0, 0): [3.0]}),
    "paraperspective near/far": (PARA, PARA_POINTS, {"near": 1.5, "far": 3.0},
                                 {(2, 2): [0], (3, 3): [1], (0, 0): [7]},
                                 {(2, 2): [2.0], (3, 3): [2.0], (0, 0): [3.0]}),
    "paraperspective radius 1.5": (PARA, np.array([[0, 0, 1.5], [2, 2, 2.5]]), {"radius": 1.5},
                                   # 0 at (2.5, 2.5) d 2, 1: z 3, g 0.25, (3.5, 3.5) d 3;
                                   # 3x3 blocks, 0 nearer on the overlap
                                   {**{(r, c): [0] for r in (1, 2, 3) for c in (1, 2, 3)},
                                    (2, 4): [1], (3, 4): [1], (4, 2): [1], (4, 3): [1], (4, 4): [1]},
                                   {**{(r, c): [2.0] for r in (1, 2, 3) for c in (1, 2, 3)},
                                    (2, 4): [3.0], (3, 4): [3.0], (4, 2): [3.0], (4, 3): [3.0],
                                    (4, 4): [3.0]}),
    "pushbroom": (ck.LinearPushbroom(np.array([[1.0, 0, 0, 2.5], [0, 1.0, 0, 0], [0, 0, 1.0, 0]])),
                  np.array([[0, 2.5, 1.0], [0, 5.0, 2.0], [1, 1, 0.5], [0, 0, -1.0], [-2.5, 0, 1.0]]), {},
                  # u = X + 2.5, v = Y / Z, depth Z
                  {(2, 2): [0], (2, 3): [2], (0, 0): [4]},
                  {(2, 2): [1.0], (2, 3): [0.5], (0, 0): [1.0]}),
    "pushbroom oblique, ties": (PUSH, PUSH_POINTS, {"k": 2},
                                {(2, 2): [0, 1], (2, 3): [2, 3], (0, 0): [6]},
                                {(2, 2): [1.0, 2.0], (2, 3): [1.5, 1.5], (0, 0): [2.0]}),
    "pushbroom oblique k=1": (PUSH, PUSH_POINTS, {},
                              {(2, 2): [0], (2, 3): [2], (0, 0): [6]},
                              {(2, 2): [1.0], (2, 3): [1.5], (0, 0): [2.0]}),
    "pushbroom near = far": (PUSH, PUSH_POINTS, {"near": 1.5, "far": 1.5, "k": 2},
                             {(2, 3): [2, 3]}, {(2, 3): [1.5, 1.5]}),
    "pushbroom radius 1": (PUSH, np.array([[0, 2.5, 1.0], [-2.5, 0.5, 1.75], [1.0, 3.0, 1.0]]),
                           {"radius": 1.0},
                           # 0 at (2.5, 2.5) d 1: a plus; 1: w 0.5, (0, 1) d 0.5: centres
                           # (0.5, 0.5), (0.5, 1.5); 2: w 1.5, (3.5, 2) d 1.5: centres (3.5, 1.5)
                           # and (3.5, 2.5), the latter 0's
                           {(2, 2): [0], (1, 2): [0], (3, 2): [0], (2, 1): [0], (2, 3): [0],
                            (0, 0): [1], (1, 0): [1], (1, 3): [2]},
                           {(2, 2): [1.0], (1, 2): [1.0], (3, 2): [1.0], (2, 1): [1.0],
                            (2, 3): [1.0], (0, 0): [0.5], (1, 0): [0.5], (1, 3): [1.5]}),
}


def _expected(shape, k, want, want_depth):
    """Index and depth buffers from the hand-computed {(row, col): [...]} dicts."""
    assert want.keys() == want_depth.keys()
    depth = np.full(shape + ((k,) if k > 1 else ()), INF, np.float32)
    index = np.full(depth.shape, -1, np.int64)
    for pix, idx in want.items():
        assert len(want_depth[pix]) == len(idx) <= k
        for j, (i, d) in enumerate(zip(idx, want_depth[pix])):
            sl = pix + ((j,) if k > 1 else ())
            index[sl] = i
            depth[sl] = np.float32(d)
    return index, depth


@pytest.mark.parametrize("name", list(GOLDENS))
def test_golden_points(name, render):
    cam, pts, kw, want, want_depth = GOLDENS[name]
    k = kw.get("k", 1)
    res = render(pts, cam, 5, 5, **kw)
    expect, expect_depth = _expected((5, 5), k, want, want_depth)
    np.testing.assert_array_equal(res.index, expect)
    # the hand-computed depths, literally
    np.testing.assert_array_equal(res.depth, expect_depth)
    # depth is the owner's depth rounded to float32, +inf where empty
    d = cam.project(pts).depth
    exp_depth = np.where(expect >= 0, d[np.maximum(expect, 0)].astype(np.float32), np.float32(INF))
    np.testing.assert_array_equal(res.depth, exp_depth)
    assert res.depth.dtype == np.float32 and res.index.dtype == np.int64


LINE = ck.LineCamera(np.array([[2.0, 2.5, 0.0], [0.0, 1.0, 0.0]]))
LINE_POINTS = np.array([[0, 1.0], [0, 2.0], [1, 1.0], [0, -1.0], [1.25, 1.0], [-1.25, 1.0],
                        [1.0, 0.0]])  # 6: w = 0, not imaged


def test_golden_line_camera(render):
    res = render(LINE_POINTS, LINE, 5, None)
    np.testing.assert_array_equal(res.index, [5, -1, 0, -1, 2])
    np.testing.assert_array_equal(res.depth, np.array([1, INF, 1, INF, 1], np.float32))
    res = render(LINE_POINTS, LINE, 5, 1, k=2)
    np.testing.assert_array_equal(res.index, [[5, -1], [-1, -1], [0, 1], [-1, -1], [2, -1]])
    np.testing.assert_array_equal(res.depth, np.array(
        [[1, INF], [INF, INF], [1, 2], [INF, INF], [1, INF]], np.float32))
    res = render(LINE_POINTS, LINE, 5, None, radius=1.0)
    # u: 0 -> 2.5, 1 -> 2.5 (depth 2), 2 -> 4.5, 4 -> 5.0, 5 -> 0.0; col 3 (centre 3.5) and col 4
    # (4.5) are depth-1 ties: 0 beats 2 and 2 beats 4
    np.testing.assert_array_equal(res.index, [5, 0, 0, 0, 2])
    np.testing.assert_array_equal(res.depth, np.ones(5, np.float32))


# A rotated, unnormalised line camera: optical axis r2 = (0.6, 0.8), r1 = (0.8, -0.6), centre 0,
# alpha 2, x0 2.5, times 5: P = 5 K2 R2 = [[15.5, 4, 0], [3, 4, 0]]. Camera coordinates
# xc = 0.8 X - 0.6 Y, wc = 0.6 X + 0.8 Y (the depth, P^2 / ||m2||), u = 2 xc / wc + 2.5. Each point
# is written from its (xc, wc): (X, Y) = (0.8 xc + 0.6 wc, -0.6 xc + 0.8 wc).
LINE_ROT = ck.LineCamera(np.array([[15.5, 4.0, 0.0], [3.0, 4.0, 0.0]]))
LINE_ROT_POINTS = np.array([
    [3.0, 4.0],    # 0: (0, 5) -> u 2.5 col 2, depth 5
    [1.5, 2.0],    # 1: (0, 2.5) -> u 2.5 col 2, depth 2.5
    [1.9, 1.7],    # 2: (0.5, 2.5) -> u 2.9 col 2, depth 2.5: tie with 1
    [-1.2, -1.6],  # 3: (0, -2) -> behind the camera
    [0.8, -0.6],   # 4: (1, 0) -> w = 0, not imaged
    [3.6, -0.2],   # 5: (3, 2) -> u 5.5: off-image, depth 2
    [-0.2, 1.4],   # 6: (-1, 1) -> u 0.5 col 0, depth 1
    [5.6, 0.8],    # 7: (4, 4) -> u 4.5 col 4, depth 4
    [-1.2, 3.4],   # 8: (-3, 2) -> u -0.5: off-image, depth 2
])


def test_golden_line_camera_rotated(render):
    res = render(LINE_ROT_POINTS, LINE_ROT, 5, None)
    np.testing.assert_array_equal(res.index, [6, -1, 1, -1, 7])
    np.testing.assert_array_equal(res.depth, np.array([1, INF, 2.5, INF, 4], np.float32))
    res = render(LINE_ROT_POINTS, LINE_ROT, 5, None, k=3)
    np.testing.assert_array_equal(res.index, [[6, -1, -1], [-1, -1, -1], [1, 2, 0],
                                              [-1, -1, -1], [7, -1, -1]])
    np.testing.assert_array_equal(res.depth, np.array(
        [[1, INF, INF], [INF] * 3, [2.5, 2.5, 5], [INF] * 3, [4, INF, INF]], np.float32))
    res = render(LINE_ROT_POINTS, LINE_ROT, 5, None, near=2.0, far=4.0)
    # 6 (depth 1) and 0 (5) clipped: col 2 keeps 1, col 4 keeps 7 at the far bound
    np.testing.assert_array_equal(res.index, [-1, -1, 1, -1, 7])
    np.testing.assert_array_equal(res.depth, np.array([INF, INF, 2.5, INF, 4], np.float32))
    res = render(LINE_ROT_POINTS, LINE_ROT, 5, None, radius=1.25)
    # centres 0.5 .. 4.5 within 1.25 of u: col 0 <- 6 (d 1), 8 (d 2); col 1 <- 0, 1, 6: 6;
    # col 2 <- 0, 1, 2: 1 (tie with 2); col 3 <- 0, 1, 2, 7: 1; col 4 <- 5 (d 2), 7 (d 4): 5
    np.testing.assert_array_equal(res.index, [6, 6, 1, 1, 5])
    np.testing.assert_array_equal(res.depth, np.array([1, 1, 2.5, 2.5, 2], np.float32))
    # the depths are the distances along the optical axis
    np.testing.assert_allclose(LINE_ROT.project(LINE_ROT_POINTS[[0, 1, 6, 7]]).depth,
                               [5, 2.5, 1, 4], rtol=1e-12)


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
