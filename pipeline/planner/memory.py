"""A pad of free heap kept for the planner's short-lived arrays (glibc's ``M_TOP_PAD``).

A plan makes thousands of temporary arrays of 10–700 kB. With glibc's defaults the top of
the heap is given back to the system whenever more than 128 kB of it is free and taken
again by the next array, so a plan spends a fifth of its time in page faults (measured:
~580 per HMP plan, 2 ms of system time). Keeping :data:`HEAP_TOP_PAD_BYTES` of the freed
top in the process, as ``MALLOC_TOP_PAD_`` would, avoids them; nothing else changes (no
value computed, and memory beyond the pad is still returned).
"""

from __future__ import annotations

import ctypes
import functools
import os

#: Free heap kept at its top when it is trimmed (bytes).
HEAP_TOP_PAD_BYTES = 16 * 2**20

_M_TOP_PAD = -2  # glibc malloc.h


@functools.cache
def keep_heap_pad() -> bool:
    """Set glibc's ``M_TOP_PAD`` to :data:`HEAP_TOP_PAD_BYTES` once (process-wide).

    Left alone when the environment sets ``MALLOC_TOP_PAD_``. Returns whether it was set
    (False without glibc: macOS, Windows, musl).
    """
    if "MALLOC_TOP_PAD_" in os.environ:
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError, TypeError):  # no mallopt (macOS, Windows, musl)
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_TOP_PAD, HEAP_TOP_PAD_BYTES))
