"""The decorator of the hot numba kernels that allocate nothing: compiled without numba's reference counting.

numba counts a reference of every array a function receives (per call, and per use of an inlined function), and
each count is an atomic operation on the array's header. In the grid searches that was most of the time: gdb
counted 85.7k increments in one paper-map4 search of 1275 expansions (9 per exact move test, 34 per expansion),
6.8k once the move test, the expansion and the searches' steps were compiled without it (the bidirectional
search 1.5-1.9x faster). A function compiled so must not allocate or keep an array it did not receive; it may
call kernels that do, which count their own references.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from numba import njit

__all__ = ["njit_no_refcount", "njit_no_refcount_inline"]

_F = TypeVar("_F", bound=Callable[..., Any])


def njit_no_refcount(function: _F) -> _F:
    """``njit(cache=True, nogil=True)`` without reference counting (numba's ``_nrt=False``)."""
    compiled: _F = njit(cache=True, nogil=True, _nrt=False)(function)  # type: ignore[call-overload]
    return compiled


def njit_no_refcount_inline(function: _F) -> _F:
    """``njit_no_refcount``, inlined (numba's ``inline="always"``) into its callers, which must be compiled
    without reference counting too (an inlined body counts references in a caller that counts them)."""
    compiled: _F = njit(cache=True, nogil=True, _nrt=False, inline="always")(function)  # type: ignore[call-overload]
    return compiled
