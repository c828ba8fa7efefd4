"""What a plan needs that depends on the map alone (its problems, the inflated zones), or on the map
and the lattice (the free-distance field, the grid distance to a goal), computed once and kept in
memory keyed by value, so replans and campaign runs on one map reuse it.

A NoFlyMap is a frozen dataclass of numpy arrays, which stay writable: the key is a digest of its
contents (extent, each zone's kind and numbers, as float64), taken at every plan (microseconds), so
a map changed in place is a new key, never a stale table. Frame and units as planner/map.py. In
memory only (no files), bounded: the least recently used entries are dropped.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict

import numpy as np

from skyscout.planner import kernels
from skyscout.planner.map import CircleZone, Inflated, NoFlyMap, PolygonZone, Zones

_MISS = object()


class Lru:
    """A bounded least-recently-used table, safe across threads (a value may be made twice by two
    threads at once: both are equal, the later is kept). Bounded in entries, and in bytes for numpy
    arrays (a 5-million-cell lattice's field is 1.7 MB)."""

    def __init__(self, maxsize: int, maxbytes: int | None = None):
        self._d: OrderedDict = OrderedDict()
        self._max, self._max_bytes, self._bytes = int(maxsize), maxbytes, 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key, make):
        """The value for key, made by make() when absent (outside the lock: it may take milliseconds)."""
        with self._lock:
            v = self._d.get(key, _MISS)
            if v is not _MISS:
                self._d.move_to_end(key)
                self.hits += 1
                return v
        v = make()
        with self._lock:
            self.misses += 1
            old = self._d.pop(key, _MISS)
            if old is not _MISS:
                self._bytes -= _nbytes(old)
            self._d[key] = v
            self._bytes += _nbytes(v)
            while len(self._d) > 1 and (len(self._d) > self._max
                                        or (self._max_bytes is not None and self._bytes > self._max_bytes)):
                self._bytes -= _nbytes(self._d.popitem(last=False)[1])
        return v

    def clear(self) -> None:
        with self._lock:
            self._d.clear()
            self._bytes = 0
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._d)


def _nbytes(v) -> int:
    return int(v.nbytes) if isinstance(v, np.ndarray) else 0


_PROBLEMS = Lru(64)  # map digest -> NoFlyMap.problems()
_INFLATED = Lru(64)  # (map digest, margin) -> (Inflated, Zones)
_FIELDS = Lru(64, 32 << 20)  # (map digest, margin, lattice, cap) -> free field (ni, nj)
_GOAL_DISTANCE = Lru(64, 32 << 20)  # (field key, goal) -> grid distance to the goal (ni, nj)


def _feed(h, a) -> None:
    arr = np.ascontiguousarray(a, dtype=float)
    h.update(repr(arr.shape).encode())
    h.update(arr.tobytes())


def map_digest(world: NoFlyMap) -> bytes | None:
    """A digest (16 bytes) of the map's contents: equal maps, equal digests. None when the map holds
    something that is not a number array or not a zone (then nothing is cached for it)."""
    h = hashlib.blake2b(digest_size=16)
    try:
        _feed(h, world.extent_ne_m)
        for z in world.zones:
            if type(z) is PolygonZone:
                h.update(b"P")
                _feed(h, z.vertices_ne_m)
            elif type(z) is CircleZone:
                h.update(b"C")
                _feed(h, z.center_ne_m)
                _feed(h, z.radius_m)
            else:
                return None
    except (TypeError, ValueError):
        return None
    return h.digest()


def map_problems(world: NoFlyMap, digest: bytes | None) -> list[tuple[str, str]]:
    """world.problems(), once per map."""
    if digest is None:
        return world.problems()
    return list(_PROBLEMS.get(digest, world.problems))


def inflated(world: NoFlyMap, margin_m: float, digest: bytes | None) -> tuple[Inflated, Zones]:
    """Inflated.build(world, margin_m) and its kernel_zones(), once per map and margin [m]."""
    def make():
        infl = Inflated.build(world, margin_m)
        return infl, infl.kernel_zones()
    if digest is None:
        return make()
    return _INFLATED.get((digest, float(margin_m)), make)


def inflated_map(world: NoFlyMap, margin_m: float) -> Inflated:
    """Inflated.build(world, margin_m), once per map and margin [m] (the map's digest taken here)."""
    return inflated(world, margin_m, map_digest(world))[0]


def inflated_map_zones(world: NoFlyMap, margin_m: float) -> Zones:
    """Inflated.build(world, margin_m).kernel_zones(), once per map and margin [m] (the map's digest taken here)."""
    return inflated(world, margin_m, map_digest(world))[1]


def field_key(digest: bytes | None, margin_m: float, origin, grid_m: float, ni: int, nj: int, cap_m: float):
    """The key of a lattice's free field: map, margin [m], lattice (origin (2,) [m], spacing [m],
    shape) and cap [m]; None when the map is not cached."""
    if digest is None:
        return None
    o = np.ascontiguousarray(origin, dtype=float)
    return digest, float(margin_m), o.tobytes(), float(grid_m), int(ni), int(nj), float(cap_m)


def free_field(key, lattice_points, zones: Zones, cap_m: float, ni: int, nj: int) -> np.ndarray:
    """kernels.free_field over the lattice (ni, nj) [m], once per field_key. lattice_points():
    the (ni * nj, 2) lattice positions [m], called only when the field is made."""
    def make():
        pts = np.ascontiguousarray(lattice_points(), dtype=float)
        return kernels.free_field(pts, float(cap_m), zones).reshape(ni, nj)
    if key is None:
        return make()
    return _FIELDS.get(key, make)


def goal_distance(key, goal_ne_m, make) -> np.ndarray:
    """make() (the grid distance to the goal (2,) [m] over the field of key), once per field and goal."""
    if key is None:
        return make()
    return _GOAL_DISTANCE.get((key, np.ascontiguousarray(goal_ne_m, dtype=float).tobytes()), make)


def clear() -> None:
    """Drop every table (tests; memory)."""
    for t in (_PROBLEMS, _INFLATED, _FIELDS, _GOAL_DISTANCE):
        t.clear()


def stats() -> dict:
    """Hits and misses of each table, and its entries."""
    return {name: {"hits": t.hits, "misses": t.misses, "entries": len(t)}
            for name, t in (("problems", _PROBLEMS), ("inflated", _INFLATED), ("free_field", _FIELDS),
                            ("goal_distance", _GOAL_DISTANCE))}
