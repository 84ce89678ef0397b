"""IdentityCache: a value per live object and kind, never for a writeable array, the last ``size`` kept."""

from __future__ import annotations

import gc
import weakref

import numpy as np

from egws.arrays import frozen
from egws.backends.screening import facet_rays
from egws.caching import IdentityCache


def test_a_value_is_computed_once_per_live_object_and_kind() -> None:
    cache, calls = IdentityCache(4), []
    a = frozen(np.arange(3.0))

    def compute() -> float:
        calls.append(1)
        return float(a.sum())

    assert cache.get(a, "sum", compute) == cache.get(a, "sum", compute) == 3.0 and len(calls) == 1
    cache.get(a, "other", compute)
    assert len(calls) == 2  # another kind is another entry


def test_writeable_arrays_dead_objects_and_old_entries_are_not_hits() -> None:
    cache = IdentityCache(2)
    writeable = np.zeros(3)
    assert cache.get(writeable, "k", lambda: 1) == 1 and cache.get(writeable, "k", lambda: 2) == 2
    b = frozen(np.ones(2))
    cache.get(b, "k", lambda: "b")
    alive = weakref.ref(b)
    del b
    gc.collect()
    assert alive() is None  # the cache does not keep its objects alive (a reused id then finds a dead reference)
    first, second, third = (frozen(np.full(2, v)) for v in (1.0, 2.0, 3.0))
    cache.clear()
    for arr, value in ((first, 1), (second, 2), (third, 3)):
        cache.get(arr, "k", lambda value=value: value)
    assert cache.get(first, "k", lambda: "again") == "again"  # the least recently used was dropped
    assert cache.get(third, "k", lambda: "again") == 3


def test_facet_rays_are_the_same_array_for_the_same_read_only_wrenches() -> None:
    W = frozen(np.arange(12.0).reshape(2, 6))
    rays = facet_rays(W)
    assert rays is facet_rays(W) and not rays.flags.writeable
    np.testing.assert_array_equal(rays, -W)
    writeable = np.arange(12.0).reshape(2, 6)
    assert facet_rays(writeable) is not facet_rays(writeable)
