"""The searches' array heap pops in exactly the order of ``heapq`` over ``(key, tie, node)`` tuples."""

from __future__ import annotations

import heapq

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.heap_kernel import heap_grow, heap_insert, heap_lower, heap_new, heap_take, heap_update

# keys and ties from a few values, so that equal keys and equal ties (the cases the order must settle) are common
_ops = st.lists(
    st.tuples(st.booleans(), st.sampled_from([0.0, 0.5, 1.0, 1.5]), st.sampled_from([0.0, 1.0, 2.0])),
    max_size=300,
)


@settings(max_examples=200, deadline=None)
@given(_ops)
def test_pops_match_heapq_on_tuples(ops: list[tuple[bool, float, float]]) -> None:
    heap = heap_new(1)
    pos = np.full(len(ops), -1, dtype=np.int64)
    size = 0
    reference: list[tuple[float, float, int]] = []
    for node, (push, key, tie) in enumerate(ops):
        if push or size == 0:
            if size + 1 > heap.shape[0]:
                heap = heap_grow(heap)
            size = heap_insert(heap, size, key, tie, node, pos, 0)
            heapq.heappush(reference, (key, tie, node))
        else:
            got, size = heap_take(heap, size, pos, 0)
            assert got == heapq.heappop(reference)[2]
    while size > 0:
        got, size = heap_take(heap, size, pos, 0)
        assert got == heapq.heappop(reference)[2]
    assert not reference


def test_grow_keeps_entries() -> None:
    heap = heap_new(16)
    pos = np.full(16, -1, dtype=np.int64)
    size = 0
    for node in range(16):
        size = heap_insert(heap, size, float(16 - node), 0.0, node, pos, 0)
    heap = heap_grow(heap)
    assert heap.shape == (32, 3)
    order = []
    while size > 0:
        got, size = heap_take(heap, size, pos, 0)
        order.append(got)
    assert order == list(np.arange(15, -1, -1))


# (operation, node, key, tie): insert or lower a node's entry, or pop; keys from a few values (ties are common)
_indexed_ops = st.lists(
    st.tuples(
        st.sampled_from(["insert", "pop"]),
        st.integers(0, 40),
        st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0]),
        st.sampled_from([0.0, 1.0, 2.0]),
    ),
    max_size=300,
)


@settings(max_examples=200, deadline=None)
@given(_indexed_ops, st.sampled_from([0, 7]), st.booleans())
def test_indexed_heap_pops_what_stale_entries_would(
    ops: list[tuple[str, int, float, float]], base: int, combined: bool
) -> None:
    """``heap_insert``/``heap_lower``/``heap_take`` (an improved node's entry lowered in place) pop the live entries
    in the order of a heap that pushes the improved entry again and skips the stale one, and keep ``pos``; so does
    ``heap_update`` (``combined``: the searches' one call for both)."""
    heap = heap_new(64)
    pos = np.full(base + 41, -1, dtype=np.int64)
    size = 0
    reference: list[tuple[float, float, int]] = []
    best: dict[int, tuple[float, float]] = {}  # the live entry of each node in the heap
    for op, node, key, tie in ops:
        if op == "insert":
            if node in best and (key, tie) > best[node]:
                continue  # only lower: what a search does
            if combined:
                size = heap_update(heap, size, key, tie, node, pos, base, node in best)
            elif node in best:
                heap_lower(heap, key, tie, node, pos, base)
            else:
                size = heap_insert(heap, size, key, tie, node, pos, base)
            best[node] = (key, tie)
            heapq.heappush(reference, (key, tie, node))
        elif size > 0:
            got, size = heap_take(heap, size, pos, base)
            while True:  # the reference skips stale entries
                k, t, v = heapq.heappop(reference)
                if best.get(v) == (k, t):
                    break
            assert got == v
            del best[v]
        for v in best:  # every node in the heap sits where pos says
            assert heap[pos[base + v], 2] == v
    assert size == len(best)
