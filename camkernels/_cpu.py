"""All the cores for Warp's CPU backend.

Warp runs one CPU launch on one thread, and releases the GIL while it runs. So a big CPU launch is
split into disjoint ranges of its thread index, launched concurrently from a pool of Python
threads: per-pixel kernels write disjoint pixels; kernels that ``atomic_min`` into a key buffer
(CPU atomics are plain read-modify-write) get one buffer per range, merged afterwards by
elementwise min, which is order-independent, so the buffers do not depend on the number of
threads. ``CAMKERNELS_CPU_THREADS`` sets the number of threads (default: the cores this process
may run on); GPU launches are never split.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor, wait
from typing import Callable, Sequence

import numpy as np

#: Kernel threads (points, faces, pixels) below which a range is not worth its own thread.
MIN_WORK = 1 << 15
#: The extra per-thread key buffers of one CPU launch take at most this many bytes together.
EXTRA_KEY_BYTES = 1 << 30


def most_key_buffers(slots: int) -> int:
    """How many key buffers of ``slots`` int64 keys one launch may have: the caller's own plus
    extra ones within EXTRA_KEY_BYTES."""
    return 1 + EXTRA_KEY_BYTES // (8 * max(1, slots))

_pool: ThreadPoolExecutor | None = None
_pool_size = 0
_pool_lock = threading.Lock()


def threads() -> int:
    """Threads for CPU launches: ``CAMKERNELS_CPU_THREADS`` or the usable cores."""
    env = os.environ.get("CAMKERNELS_CPU_THREADS", "").strip()
    if env:
        try:
            n = int(env)
        except ValueError:
            n = 0
        if n < 1:
            raise ValueError(f"CAMKERNELS_CPU_THREADS must be a positive integer, got {env!r}")
        return n
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def ranges(total: int, device: str, *, min_work: int | None = None,
           most: int | None = None) -> list[tuple[int, int]]:
    """Split thread indices [0, total) into contiguous ranges, one per CPU thread (a single range
    on a GPU, for small launches, or with one thread). ``most`` caps the number of ranges."""
    n = 1
    if str(device).startswith("cpu") and total > 0:
        n = min(threads(), max(1, total // max(1, MIN_WORK if min_work is None else min_work)))
        if most is not None:
            n = max(1, min(n, most))
    return split(total, n)


def split(total: int, n: int) -> list[tuple[int, int]]:
    """[0, total) in min(n, total) contiguous ranges of sizes differing by at most one (one
    empty range if total is 0)."""
    if total <= 0:
        return [(0, 0)]
    n = max(1, min(n, total))
    cuts = [total * j // n for j in range(n + 1)]
    return list(zip(cuts[:-1], cuts[1:]))


def run(tasks: Sequence[Callable[[], object]], modules: Sequence[object] = (),
        device: str = "cpu") -> None:
    """Run the tasks (each one or more CPU launches) concurrently, after loading the Warp
    ``modules`` they launch from (so no thread compiles); when all have ended, re-raise the
    first error."""
    global _pool, _pool_size
    if len(tasks) == 1:
        tasks[0]()
        return
    from . import _arrays

    wp = _arrays.warp()
    for mod in modules:
        wp.load_module(mod, device=device)
    with _pool_lock:
        if _pool is None or _pool_size < len(tasks):
            # a bigger pool replaces a smaller one, which finishes what it was given
            if _pool is not None:
                _pool.shutdown(wait=False)
            _pool = ThreadPoolExecutor(max_workers=len(tasks), thread_name_prefix="camkernels-cpu")
            _pool_size = len(tasks)
        futures = [_pool.submit(t) for t in tasks]
    wait(futures)
    for f in futures:
        f.result()


def merge_keys(bufs, k: int, spare, device: str) -> None:
    """Merge the per-thread key buffers (sorted k-lists per pixel) into ``bufs[0]``; ``spare`` is
    scratch for k > 1 (k = 1, the elementwise min, runs in place)."""
    if len(bufs) == 1:
        return
    from . import _arrays
    from .kernels import keys as kk

    wp = _arrays.warp()
    if k == 1 and str(device).startswith("cpu"):
        out = bufs[0].numpy()  # shared with the Warp array: numpy's min is the faster loop
        for b in bufs[1:]:
            np.minimum(out, b.numpy(), out=out)
        return
    cur = bufs[0]
    for b in bufs[1:]:
        out = cur if k == 1 else spare
        wp.launch(kk.merge_keys, dim=cur.shape[0] // k, inputs=[cur, b, k, out], device=device)
        if out is not cur:
            cur, spare = out, cur
    if cur is not bufs[0]:
        wp.copy(bufs[0], cur)


def _after_fork_in_child() -> None:
    """A forked child has none of the parent's pool threads: start afresh."""
    global _pool, _pool_size, _pool_lock
    _pool, _pool_size, _pool_lock = None, 0, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)
