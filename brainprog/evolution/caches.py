"""Byte-budgeted caches that last a whole run: per-image colour terminals and conspicuity maps.

Each process keeps one pair of caches per budget (:func:`process_caches`); workers
always get the same shard of the images, so their caches stay warm.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

__all__ = ["BudgetCache", "ImageMemo", "process_caches", "cached_bytes"]


class BudgetCache:
    """Values under a byte budget; the least recently used go first, but never one used this round.

    A round is one batch of programs. When everything kept was used in the current
    round, a new value is simply not kept, so a working set larger than the budget
    keeps a stable part of itself instead of thrashing.
    """

    def __init__(self, budget_bytes: int):
        self.budget_bytes = budget_bytes
        self._entries: OrderedDict = OrderedDict()
        self.used_bytes = 0
        self.round = 0
        self.hits = 0
        self.misses = 0

    def new_round(self) -> None:
        self.round += 1

    def get(self, key):
        entry = self._entries.get(key)
        if entry is None:
            self.misses += 1
            return None
        self.hits += 1
        entry[2] = self.round
        self._entries.move_to_end(key)
        return entry[0]

    def put(self, key, value, nbytes: int) -> bool:
        """Keep ``value`` if room can be made for it; True if kept."""
        self.discard(key)
        if nbytes > self.budget_bytes or not self._make_room(nbytes):
            return False
        self._entries[key] = [value, nbytes, self.round]
        self.used_bytes += nbytes
        return True

    def discard(self, key) -> None:
        entry = self._entries.pop(key, None)
        if entry is not None:
            self.used_bytes -= entry[1]

    def discard_where(self, matches) -> int:
        """Drop every entry whose key ``matches`` (a predicate); the bytes freed."""
        before = self.used_bytes
        for key in [key for key in self._entries if matches(key)]:
            self.discard(key)
        return before - self.used_bytes

    def _make_room(self, nbytes: int) -> bool:
        while self.used_bytes + nbytes > self.budget_bytes:
            if not self._entries:
                return False
            oldest, entry = next(iter(self._entries.items()))
            if entry[2] == self.round:
                return False
            self.discard(oldest)
        return True


class ImageMemo:
    """One image's view of the process's map cache: the ``memo`` given to :func:`brainprog.programs.run.saliency`."""

    __slots__ = ("cache", "prefix")

    def __init__(self, cache: BudgetCache, prefix):
        self.cache = cache
        self.prefix = prefix

    def get(self, key):
        return self.cache.get((self.prefix, key))

    def __setitem__(self, key, value: np.ndarray) -> None:
        value.flags.writeable = False
        self.cache.put((self.prefix, key), value, value.nbytes)


_CACHES: dict = {}


def process_caches(terminal_bytes: int, map_bytes: int) -> tuple[BudgetCache, BudgetCache]:
    """This process's terminal and map caches for these budgets (kept for the process's life)."""
    key = (terminal_bytes, map_bytes)
    if key not in _CACHES:
        _CACHES[key] = (BudgetCache(terminal_bytes), BudgetCache(map_bytes))
    return _CACHES[key]


def cached_bytes() -> int:
    """The bytes all of this process's caches hold."""
    return sum(cache.used_bytes for pair in _CACHES.values() for cache in pair)
