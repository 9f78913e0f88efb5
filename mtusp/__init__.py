"""mtusp: minimum-time multi-UGV surveillance planning (Anisi & Ogren).

Cover the free space with maximal rectangles of diameter at most the sensor
range, assign and order them among the vehicles by Tabu search, and find
each vehicle's path through its route graph. Pure computation: the only
files it touches are the maps its readers are given.

The names below load on first use (PEP 562), so a reader of plan files
(``import mtusp.document``) does not load the planner, scipy or numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "mtusp.area": ("Area",),
    "mtusp.errors": ("MapError", "MtuspError", "PlanInputError"),
    "mtusp.maps": ("bundled_map", "coarsen", "from_array", "inflate", "load_map", "manhattan", "random_area",
                   "read_map"),
    "mtusp.params": ("PlanParams",),
    "mtusp.planner": ("METHODS", "plan", "plan_with"),
    "mtusp.document": ("Objective", "Plan", "PlanDocumentError", "PlanStats", "VehiclePlan", "Verification",
                       "plan_schema"),
    "mtusp.result": ("PlanResult",),
    "mtusp.vehicle": ("VehicleModel",),
    "mtusp.visibility": ("VerificationReport", "seen_mask", "segment_free", "verify"),
}
_HOME = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_HOME)


def __getattr__(name: str) -> Any:
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module 'mtusp' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # for type checkers and editors: the same names, imported eagerly
    from mtusp.area import Area
    from mtusp.document import (Objective, Plan, PlanDocumentError, PlanStats, VehiclePlan, Verification,
                                plan_schema)
    from mtusp.errors import MapError, MtuspError, PlanInputError
    from mtusp.maps import (bundled_map, coarsen, from_array, inflate, load_map, manhattan, random_area,
                            read_map)
    from mtusp.params import PlanParams
    from mtusp.planner import METHODS, plan, plan_with
    from mtusp.result import PlanResult
    from mtusp.vehicle import VehicleModel
    from mtusp.visibility import VerificationReport, seen_mask, segment_free, verify
