"""A 4-ary min-heap in one interleaved array, for the numba grid searches.

Entries are ``(key, tie, node)`` compared lexicographically, the order numba's ``heapq`` gives tuples, so the
searches pop in exactly the order they did over a list of tuples. Each entry is one row of a ``(capacity, 3)``
float64 array (node ids are below 2**53, so exact as floats): a comparison touches one cache line, not three,
and the four children of a node share one or two. A 4-ary heap halves the depth of a binary one; sifts move a
hole (one store per level instead of a swap). The heap grows by doubling. It is indexed: ``pos`` holds each
node's row, so that a node whose label improves has its entry lowered in place (no stale entries to skip).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners.nrt_free import njit_no_refcount

__all__ = [
    "heap_grow",
    "heap_insert",
    "heap_lower",
    "heap_new",
    "heap_take",
    "heap_update",
    "insert_entry",
    "take_entry",
]


@njit(cache=True, nogil=True, inline="always")
def heap_new(capacity):
    """An empty heap array of ``capacity`` rows (at least 16); the caller keeps the size. Inlined: one function
    less to compile on a fresh checkout."""
    return np.empty((max(capacity, 16), 3))


@njit(cache=True, nogil=True)
def heap_grow(heap):
    """The same entries in an array of twice the capacity."""
    out = np.empty((2 * heap.shape[0], 3))
    for i in range(heap.shape[0]):  # a loop, not a slice assignment: that compiles for seconds
        out[i, 0] = heap[i, 0]
        out[i, 1] = heap[i, 1]
        out[i, 2] = heap[i, 2]
    return out


@njit(cache=True, nogil=True, inline="always")
def _after(heap, a, k, t, v):
    """Row ``a`` orders after the entry ``(k, t, v)``."""
    ka = heap[a, 0]
    if ka != k:
        return ka > k
    ta = heap[a, 1]
    if ta != t:
        return ta > t
    return heap[a, 2] > v


# Indexed variants: ``pos[base + node]`` holds each entry's row, so that a node's entry is lowered in place when a
# search improves its label (``heap_lower``) instead of pushed again. The heap then holds one entry per open node
# and no stale ones: on paper-map5 the bidirectional search pushed 13.4k entries and popped 4.6k, 1.3k of them
# stale. The live entries pop in the same order as with stale ones (the order is total), so the search is the
# same; ``pos`` is read only for nodes in the heap.


@njit(cache=True, nogil=True, inline="always")
def _sift_up(heap, hole, key, tie, v, pos, base):
    while hole > 0:
        up = (hole - 1) >> 2
        if not _after(heap, up, key, tie, v):
            break
        heap[hole, 0] = heap[up, 0]
        heap[hole, 1] = heap[up, 1]
        heap[hole, 2] = heap[up, 2]
        pos[base + np.int64(heap[hole, 2])] = hole
        hole = up
    heap[hole, 0] = key
    heap[hole, 1] = tie
    heap[hole, 2] = v
    pos[base + np.int64(v)] = hole


@njit(cache=True, nogil=True, inline="always")
def heap_insert(heap, size, key, tie, node, pos, base):
    """Insert the entry of a node not in the heap (the capacity must exceed ``size``: see ``heap_grow``);
    return the new size."""
    _sift_up(heap, size, key, tie, float(node), pos, base)
    return size + 1


@njit(cache=True, nogil=True, inline="always")
def heap_lower(heap, key, tie, node, pos, base):
    """Give the entry of ``node`` (in the heap) the key ``(key, tie)``, which orders no later than its own."""
    _sift_up(heap, pos[base + node], key, tie, float(node), pos, base)


@njit(cache=True, nogil=True, inline="always")
def heap_update(heap, size, key, tie, node, pos, base, in_heap):
    """``heap_lower`` when ``in_heap``, else ``heap_insert``; return the new size. One inlined sift-up for both:
    a search that called both compiled two copies of it (each inlined call site is compiled again)."""
    hole = pos[base + node] if in_heap else size
    _sift_up(heap, hole, key, tie, float(node), pos, base)
    return size if in_heap else size + 1


@njit(cache=True, nogil=True, inline="always")
def heap_take(heap, size, pos, base):
    """Remove the smallest entry (``size > 0``); return its node and the new size."""
    top = np.int64(heap[0, 2])
    size -= 1
    k, t, v = heap[size, 0], heap[size, 1], heap[size, 2]
    hole = 0
    while True:
        first = 4 * hole + 1
        if first >= size:
            break
        best = first
        bk, bt, bv = heap[first, 0], heap[first, 1], heap[first, 2]
        for c in range(first + 1, min(first + 4, size)):
            ck, ct, cv = heap[c, 0], heap[c, 1], heap[c, 2]
            better = (ck < bk) | ((ck == bk) & ((ct < bt) | ((ct == bt) & (cv < bv))))
            # selects, not branches: most keys of a search are equal (the octile bound is exact along many
            # paths), so a branch on the comparison was as often taken as not
            best = c if better else best
            bk = ck if better else bk
            bt = ct if better else bt
            bv = cv if better else bv
        if not ((bk < k) | ((bk == k) & ((bt < t) | ((bt == t) & (bv < v))))):
            break
        heap[hole, 0] = bk
        heap[hole, 1] = bt
        heap[hole, 2] = bv
        pos[base + np.int64(bv)] = hole
        hole = best
    if size > 0:
        heap[hole, 0] = k
        heap[hole, 1] = t
        heap[hole, 2] = v
        pos[base + np.int64(v)] = hole
    return top, size


@njit_no_refcount
def take_entry(heap, size, pos, base):
    """``heap_take`` as a call without reference counting: inlined into a kernel that allocates, every inlined
    use of the heap array counts a reference (an atomic operation) per comparison."""
    return heap_take(heap, size, pos, base)


@njit_no_refcount
def insert_entry(heap, size, key, tie, node, pos, base):
    """``heap_insert`` as a call without reference counting (see ``take_entry``)."""
    return heap_insert(heap, size, key, tie, node, pos, base)
