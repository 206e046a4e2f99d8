"""The searches' array heap pops in exactly the order of ``heapq`` over ``(key, tie, node)`` tuples."""

from __future__ import annotations

import heapq

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.heap_kernel import heap_grow, heap_new, heap_pop, heap_push

# keys and ties from a few values, so that equal keys and equal ties (the cases the order must settle) are common
_ops = st.lists(
    st.tuples(st.booleans(), st.sampled_from([0.0, 0.5, 1.0, 1.5]), st.sampled_from([0.0, 1.0, 2.0])),
    max_size=300,
)


@settings(max_examples=200, deadline=None)
@given(_ops)
def test_pops_match_heapq_on_tuples(ops: list[tuple[bool, float, float]]) -> None:
    heap = heap_new(1)
    size = 0
    reference: list[tuple[float, float, int]] = []
    for node, (push, key, tie) in enumerate(ops):
        if push or size == 0:
            if size + 1 > heap.shape[0]:
                heap = heap_grow(heap)
            size = heap_push(heap, size, key, tie, node)
            heapq.heappush(reference, (key, tie, node))
        else:
            got, size = heap_pop(heap, size)
            assert got == heapq.heappop(reference)[2]
    while size > 0:
        got, size = heap_pop(heap, size)
        assert got == heapq.heappop(reference)[2]
    assert not reference


def test_grow_keeps_entries() -> None:
    heap = heap_new(16)
    size = 0
    for node in range(16):
        size = heap_push(heap, size, float(16 - node), 0.0, node)
    heap = heap_grow(heap)
    assert heap.shape == (32, 3)
    order = []
    while size > 0:
        got, size = heap_pop(heap, size)
        order.append(got)
    assert order == list(np.arange(15, -1, -1))
