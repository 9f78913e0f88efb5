"""mtusp: minimum-time multi-UGV surveillance planning (Anisi & Ogren).

Cover the free space with maximal rectangles of diameter at most the sensor
range, assign and order them among the vehicles by Tabu search, and find
each vehicle's path through its route graph. Pure computation: the only
files it touches are the maps its readers are given.
"""

from mtusp.area import Area
from mtusp.errors import MapError, MtuspError, PlanInputError
from mtusp.maps import (bundled_map, coarsen, from_array, inflate, load_map, manhattan, random_area, read_map)
from mtusp.planner import METHODS, plan
from mtusp.document import Objective, Plan, PlanDocumentError, PlanStats, VehiclePlan, Verification, plan_schema
from mtusp.result import PlanResult
from mtusp.vehicle import VehicleModel
from mtusp.visibility import VerificationReport, seen_mask, segment_free, verify

__all__ = [
    "VehicleModel",
    "Area", "MapError", "MtuspError", "PlanInputError", "bundled_map", "coarsen", "from_array", "inflate", "load_map",
    "manhattan", "random_area", "read_map", "METHODS", "plan", "Objective", "Plan", "PlanDocumentError", "PlanResult", "PlanStats",
    "VehiclePlan", "Verification", "plan_schema",
    "VerificationReport", "seen_mask", "segment_free", "verify",
]
