"""One MAVLink parameter value and how two values compare: no traffic, no imports of the link.

The types and the comparison of :mod:`mission_io.params` (which re-exports them), kept apart so
that what states parameter needs (:mod:`mission_io.autopilot`) can compare values without the
parameter protocol.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

__all__ = ["ParamValue", "PARAM_TYPES", "INTEGER_TYPES", "same_value"]

# MAV_PARAM_TYPE
PARAM_TYPES = {1: "UINT8", 2: "INT8", 3: "UINT16", 4: "INT16", 5: "UINT32", 6: "INT32", 7: "UINT64",
               8: "INT64", 9: "REAL32", 10: "REAL64"}
INTEGER_TYPES = frozenset(range(1, 9))


@dataclass(frozen=True)
class ParamValue:
    """One parameter as the vehicle reported it. ``value`` is decoded (integers as whole
    numbers); ``param_type`` is MAV_PARAM_TYPE; ``index`` 65535 (or -1) when answered by name."""

    name: str
    value: float
    param_type: int
    index: int
    count: int

    @property
    def type_name(self) -> str:
        return PARAM_TYPES.get(self.param_type, f"type {self.param_type}")

    @property
    def is_integer(self) -> bool:
        return self.param_type in INTEGER_TYPES


def same_value(a: float, b: float, param_type: int) -> bool:
    """Whether two values are the same parameter value: integers exactly (after rounding),
    floats after float32 rounding, with a relative tolerance of 1e-6 for printing noise."""
    if param_type in INTEGER_TYPES:
        return round(a) == round(b)
    fa, fb = f32(a), f32(b)
    if math.isnan(fa) or math.isnan(fb):
        return math.isnan(fa) and math.isnan(fb)
    return fa == fb or abs(fa - fb) <= 1e-6 * max(abs(fa), abs(fb))


def f32(x: float) -> float:
    """The value as it survives a float32 MAVLink field."""
    return struct.unpack("<f", struct.pack("<f", x))[0]
