"""The ownership key shared by the point and mesh kernels.

An int64 whose high word is the float32 depth's bits made order-preserving (signed: negative
depths of affine cameras order correctly) and whose low word is the point / face index within the
launch, so ``atomic_min`` keeps the smallest (depth32, index): nearest wins, ties go to the lower
index, whatever the order of the atomics.
"""

import warp as wp

#: The key of an empty slot (the largest int64), as a Python int for buffer fills and as a
#: kernel constant.
EMPTY_KEY = 0x7FFFFFFFFFFFFFFF
EMPTY = wp.constant(wp.int64(EMPTY_KEY))
_LOW = wp.constant(wp.int64(0xFFFFFFFF))
_WORD = wp.constant(wp.int64(0x100000000))
_MAG = wp.constant(wp.int32(0x7FFFFFFF))
ZERO = wp.constant(wp.float64(0.0))
HALF = wp.constant(wp.float64(0.5))
ONE = wp.constant(wp.float64(1.0))


@wp.func
def finite(x: wp.float64) -> bool:
    """x is neither NaN nor infinite (inf - inf and NaN - NaN are NaN); plain arithmetic."""
    return x - x == ZERO


@wp.func
def finite32(x: wp.float32) -> bool:
    """float32 twin of ``finite``."""
    return x - x == wp.float32(0.0)


@wp.func
def depth_word(d: wp.float32) -> wp.int32:
    """The float32 depth's bits made order-preserving: a key's high word."""
    b = wp.cast(d, wp.int32)
    if b < 0:
        b = b ^ _MAG
    return b


@wp.func
def key_word(key: wp.int64) -> wp.int32:
    """The high (depth) word of a key."""
    return wp.int32(key >> wp.int64(32))


@wp.func
def depth_key(d: wp.float32, i: wp.int32) -> wp.int64:
    """Key of (depth, index): order-preserving depth bits * 2^32 + index."""
    return wp.int64(depth_word(d)) * _WORD + wp.int64(i)


@wp.func
def key_depth(key: wp.int64) -> wp.float32:
    """The float32 depth of a key."""
    b = key_word(key)
    if b < 0:
        b = b ^ _MAG
    return wp.cast(b, wp.float32)


@wp.func
def key_index(key: wp.int64) -> wp.int64:
    """The launch-local index of a key."""
    return key & _LOW


@wp.kernel(enable_backward=False)
def merge_keys(a: wp.array(dtype=wp.int64), b: wp.array(dtype=wp.int64), k: int,
               out: wp.array(dtype=wp.int64)):
    """Per pixel, the k smallest of two sorted k-lists of keys (k = 1: elementwise min)."""
    base = wp.tid() * k
    x = int(0)
    y = int(0)
    for j in range(k):
        # x + y == j < k, so both lists still have an entry
        if a[base + x] <= b[base + y]:
            out[base + j] = a[base + x]
            x += 1
        else:
            out[base + j] = b[base + y]
            y += 1
