"""The floor the rovers of one mock fleet share: where each one is, in a small shared file.

:class:`MockFleet` (``mtusp mock-fleet``) creates one world file and hands its path to every
rover process; each rover writes its own slot (radius, its last few timed positions) and reads
the others' to find contact (:mod:`fleet.mock.collision`). Rovers started on their own
(``python -m fleet.mock`` without ``--world``) have no world and cannot touch each other.

Layout: a 16-byte header, then one 512-byte slot per system id (0..255). A slot is written
by its own rover only, under a sequence counter (odd while writing; readers retry), except its
"hit" words, which another rover writes to tell this one it was hit. Times are
``time.monotonic()`` seconds, the same clock in every process of the machine.
"""

from __future__ import annotations

import mmap
import os
import struct
import tempfile
from dataclasses import dataclass

from fleet.mock.errors import MockSpecError

MAGIC = b"MTW1"
SAMPLES = 16
_HEADER = struct.Struct("<4sI8x")
_SLOT_SIZE = 512
_SLOTS = 256
_HEAD = struct.Struct("<IIdII")       # seq, present, radius_m, newest sample index, samples written
_SAMPLE = struct.Struct("<ddd")       # t_s, lat_e7, lon_e7
_HIT = struct.Struct("<IIddd")        # hit by (sysid), hit count, centre distance (m), where (lat_e7, lon_e7)
_PRESENT_BYTE = 4                     # the low byte of the head's "present" word (0 or 1)
_HIT_OFFSET = _HEAD.size + SAMPLES * _SAMPLE.size
SIZE = _HEADER.size + _SLOTS * _SLOT_SIZE
assert _HIT_OFFSET + _HIT.size <= _SLOT_SIZE


@dataclass(frozen=True)
class Track:
    """One rover as the world holds it: its radius and its last positions, oldest first."""

    sysid: int
    radius_m: float
    samples: tuple[tuple[float, float, float], ...]   # (t_s, lat_e7, lon_e7)


class World:
    """A world file mapped into this process. ``World.create()`` makes a new one."""

    def __init__(self, path: str) -> None:
        self.path = path
        try:
            with open(path, "r+b") as f:
                self._map = mmap.mmap(f.fileno(), SIZE)
        except (OSError, ValueError) as exc:
            raise MockSpecError(f"world file {path}: {getattr(exc, 'strerror', None) or exc}") from None
        magic, _ = _HEADER.unpack_from(self._map, 0)
        if magic != MAGIC:
            self._map.close()
            raise MockSpecError(f"world file {path} is not a mock-fleet world")
        self._seen_hits: dict[int, int] = {}

    @classmethod
    def create(cls, directory: str | None = None) -> "World":
        """A new, empty world file (in /dev/shm where there is one); :meth:`remove` deletes it."""
        if directory is None and os.path.isdir("/dev/shm"):
            directory = "/dev/shm"
        fd, path = tempfile.mkstemp(prefix="mtusp-world-", suffix=".bin", dir=directory)
        with os.fdopen(fd, "wb") as f:
            f.write(_HEADER.pack(MAGIC, _SLOTS) + bytes(SIZE - _HEADER.size))
        return cls(path)

    def close(self) -> None:
        self._map.close()

    def remove(self) -> None:
        self.close()
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass

    @staticmethod
    def _offset(sysid: int) -> int:
        if not 0 <= sysid < _SLOTS:
            raise MockSpecError(f"sysid {sysid} has no world slot (0..{_SLOTS - 1})")
        return _HEADER.size + sysid * _SLOT_SIZE

    # -- own slot --------------------------------------------------------------------------
    def publish(self, sysid: int, radius_m: float, t_s: float, lat_e7: float, lon_e7: float) -> None:
        """Add a timed position to ``sysid``'s track (the rover's own process only)."""
        base = self._offset(sysid)
        seq, _, _, newest, count = _HEAD.unpack_from(self._map, base)
        index = (newest + 1) % SAMPLES if count else 0
        _HEAD.pack_into(self._map, base, seq + 1, 1, radius_m, newest, count)        # odd: writing
        _SAMPLE.pack_into(self._map, base + _HEAD.size + index * _SAMPLE.size, t_s, lat_e7, lon_e7)
        _HEAD.pack_into(self._map, base, seq + 2, 1, radius_m, index, min(count + 1, SAMPLES))

    def leave(self, sysid: int) -> None:
        """``sysid`` is no longer on the floor (its process stops cleanly)."""
        base = self._offset(sysid)
        seq = _HEAD.unpack_from(self._map, base)[0]
        _HEAD.pack_into(self._map, base, seq + 2, 0, 0.0, 0, 0)

    def take_hit(self, sysid: int) -> tuple[int, float, tuple[float, float]] | None:
        """(the other's sysid, centre distance, where ``sysid`` was when they touched) if another
        rover reported hitting ``sysid`` since the last call, else None."""
        by, count, dist, lat_e7, lon_e7 = _HIT.unpack_from(self._map, self._offset(sysid) + _HIT_OFFSET)
        if count == self._seen_hits.get(sysid, 0):
            return None
        self._seen_hits[sysid] = count
        return by, dist, (lat_e7, lon_e7)

    # -- the others ------------------------------------------------------------------------
    def report_hit(self, target: int, by: int, distance_m: float, at_e7: tuple[float, float]) -> None:
        """Tell ``target`` that ``by`` ran into it, ``target`` being at ``at_e7`` (as ``by`` saw it)."""
        off = self._offset(target) + _HIT_OFFSET
        count = _HIT.unpack_from(self._map, off)[1]
        _HIT.pack_into(self._map, off, by, count + 1, distance_m, *at_e7)

    def track(self, sysid: int) -> Track | None:
        """``sysid``'s radius and samples, or None if it is not on the floor."""
        base = self._offset(sysid)
        for _ in range(100):
            seq, present, radius, newest, count = _HEAD.unpack_from(self._map, base)
            if seq & 1:
                continue
            if not present or not count:
                return None
            order = [(newest - k) % SAMPLES for k in range(count - 1, -1, -1)]
            samples = tuple(_SAMPLE.unpack_from(self._map, base + _HEAD.size + i * _SAMPLE.size) for i in order)
            if _HEAD.unpack_from(self._map, base)[0] == seq:
                return Track(sysid, radius, samples)
        return None

    def others(self, sysid: int) -> list[Track]:
        """Every other rover on the floor (a rover checks this at every step: the empty slots are
        passed over by their "present" byte alone, the others read under their sequence counter)."""
        present = self._map[_HEADER.size + _PRESENT_BYTE:SIZE:_SLOT_SIZE]   # one byte a slot
        out = []
        for other, flag in enumerate(present):
            if flag and other != sysid:
                t = self.track(other)
                if t is not None:
                    out.append(t)
        return out
