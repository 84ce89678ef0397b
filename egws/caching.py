"""A small cache of values derived from an object, keyed by the object's identity and dropped with it.

Per-object data (a mesh's surface data, the rays of its read-only wrenches) is derived once and found again by
the object's ``id``. The cache holds the object weakly: an entry whose object has been collected is a miss, even
when a new object reuses the id. The last ``size`` entries are kept, the least recently used dropped first. A
writeable numpy array is never cached (it may change in place).
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

__all__ = ["IdentityCache"]

T = TypeVar("T")


class IdentityCache:
    """Values derived from objects, by ``(id(obj), kind)``, weakly, the last ``size`` (thread-safe).

    Parameters
    ----------
    size
        How many entries are kept.
    """

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self._entries: dict[tuple[int, str], tuple[weakref.ref[Any], object]] = {}
        self._lock = threading.Lock()

    def get(self, obj: Any, kind: str, compute: Callable[[], T]) -> T:
        """``compute()``, or the value computed before for the same ``obj`` (alive) and ``kind``."""
        if isinstance(obj, np.ndarray) and obj.flags.writeable:
            return compute()
        key = (id(obj), kind)
        with self._lock:
            hit = self._entries.pop(key, None)
            if hit is not None and hit[0]() is obj:  # a dead reference: the id was reused by a new object
                self._entries[key] = hit  # most recently used last
                return hit[1]  # type: ignore[return-value]
        value = compute()
        with self._lock:
            self._entries[key] = (weakref.ref(obj), value)
            while len(self._entries) > self.size:
                del self._entries[next(iter(self._entries))]
        return value

    def clear(self) -> None:
        """Drop every entry."""
        with self._lock:
            self._entries.clear()
