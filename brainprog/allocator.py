"""The C allocator of a process that scores programs or runs a detector, told to keep the memory it frees.

The stream makes and drops many arrays of 0.1-2 MB (a stack of images, one pyramid level).
glibc hands each such block back to the kernel when it is freed (it is above glibc's mmap
threshold, or it lies at the top of the heap) and asks for it again for the next array, so
every 4 KiB page faults in afresh. With the blocks kept, one horse_5fold run spent 0.6 s in
the kernel instead of 1.6 s and evolved 5-9 % faster (``benchmarks/RESULTS.md``, "Speed,
second round" §1d). Only where memory comes from changes: not one number does. A process
keeps up to :data:`TRIM_THRESHOLD_BYTES` of freed memory at the top of its heap.
"""

from __future__ import annotations

import ctypes
import functools
import sys

__all__ = [
    "M_TRIM_THRESHOLD",
    "M_MMAP_THRESHOLD",
    "MMAP_THRESHOLD_BYTES",
    "TRIM_THRESHOLD_BYTES",
    "keep_freed_memory",
    "return_freed_memory",
]

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameters (``malloc.h``)."""
MMAP_THRESHOLD_BYTES = 32 * 2**20
"""Blocks smaller than this come from the heap, so that freeing them keeps their pages."""
TRIM_THRESHOLD_BYTES = 128 * 2**20
"""Free memory at the top of the heap up to this size is kept, not returned to the kernel."""


@functools.cache
def keep_freed_memory() -> bool:
    """Set :data:`MMAP_THRESHOLD_BYTES` and :data:`TRIM_THRESHOLD_BYTES` once per process.

    Returns True when the C library took both (glibc), False where it has no ``mallopt``
    (macOS, Windows) or refused; the process then runs as before.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    )


def return_freed_memory() -> bool:
    """Hand the memory the process freed and kept back to the kernel (glibc's ``malloc_trim``), as at the
    end of a run whose caches were dropped; False where the C library has no ``malloc_trim``."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        trim = ctypes.CDLL(None).malloc_trim
    except (OSError, AttributeError):
        return False
    trim.argtypes = (ctypes.c_size_t,)
    trim.restype = ctypes.c_int
    trim(0)
    return True
