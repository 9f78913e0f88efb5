"""The framing of raw MAVLink on ``mtusp/fleet/<v>/mavlink``: a direction byte, the time, the frame.

The bridge (:mod:`fleet.vehiclebridge`) packs what it forwards; the coordinator's link
(:mod:`fleet.link`), the recorder and the replay (:mod:`fleet.replay`) unpack it.
"""

from __future__ import annotations

import struct

from fleet.errors import RecordError

__all__ = ["MAVLINK_HEADER", "pack_mavlink", "unpack_mavlink"]

MAVLINK_HEADER = struct.Struct("<cq")  # direction b"I"/b"O", t_ns; then the raw frame


def pack_mavlink(direction: str, raw: bytes, t_ns: int) -> bytes:
    """Frame one raw MAVLink message for ``mtusp/fleet/<v>/mavlink``.

    ``direction`` is as seen by the bridge: "out"/"tx" towards the autopilot, else "in".
    """
    d = b"O" if str(direction).lower() in ("out", "tx", "o", "send", "sent") else b"I"
    return MAVLINK_HEADER.pack(d, int(t_ns)) + bytes(raw)


def unpack_mavlink(payload: bytes) -> tuple[str, int, bytes]:
    """(direction "rx"/"tx" as the run log names it, t_ns, raw) from a ``mtusp/fleet/<v>/mavlink`` payload."""
    if len(payload) < MAVLINK_HEADER.size:
        raise RecordError(f"mavlink payload of {len(payload)} bytes is too short")
    d, t_ns = MAVLINK_HEADER.unpack_from(payload)
    return ("tx" if d == b"O" else "rx"), t_ns, bytes(payload[MAVLINK_HEADER.size:])
