"""Planning inputs in the run log, and re-planning from them (``mtusp log replan``).

The coordinator logs, next to every plan, what the planner was given: the
survivors and their (snapped) starts, the unseen cells, the settings, the
seed, the version of the plan it warm-started from and the number of search
iterations the run actually did (``/plan/request``), and once the grid it
plans on (``/map/grid``). The planner depends on time only through where it
stops; the logged plan's ``stats.replay`` records every such decision of the
default method (coarsening, distance hubs, candidates viewed, where the deadline
cut a local search), so planning again from those inputs with that iteration
count and that record gives the same plan: a run's replanning decisions can be checked, or a changed
planner compared, from its log alone, without rovers.
"""

from __future__ import annotations

import base64
import logging
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from mission_io.mcaplog import topics

log = logging.getLogger(__name__)


def _range_json(range_m: float) -> float | None:
    return None if math.isinf(range_m) else float(range_m)


def _range_of(value: Any) -> float:
    return math.inf if value is None else float(value)


@dataclass(frozen=True)
class LoggedKnob:
    """A planning knob (a field of :class:`mtusp.params.PlanParams`) as ``/plan/request`` holds it:
    its ``key`` there, how it is written, how it is read back (None: not read, the replan sets it)."""

    field: str
    key: str
    write: Callable[[Any], Any]
    read: Callable[[Any], Any] | None = None


#: The knobs a /plan/request holds, in the record's order; each is a PlanParams field. A field of
#: PlanParams not here is in NOT_LOGGED with where a replan takes it from (tests/fleet/test_reproduce.py
#: fails on a new knob that is in neither, or on a key the /plan/request schema does not name).
LOGGED_KNOBS: tuple[LoggedKnob, ...] = (
    LoggedKnob("sensor_range_m", "sensor_range_m", _range_json, _range_of),
    LoggedKnob("alpha", "alpha", float, float),
    LoggedKnob("finish", "finish", str, str),
    LoggedKnob("seed", "seed", int, int),
    LoggedKnob("time_limit_s", "seconds", float),  # a replan is bounded by the logged iterations instead
)
NOT_LOGGED: dict[str, str] = {
    "iterations": "the request's iterations: how many the run did, not the bound it was given",
    "vehicle": "the logged plan's vehicle block", "separation_m": "the logged plan's separation_m",
    "method": "not logged: planned again with the default", "cover": "not logged: the default",
    "set_search_share": "not logged: the default", "separation_tolerance": "not logged: the default",
    "keep_out": "not logged: already burnt into the logged grid",
    "head_starts_m": "not logged (the /plan/request schema is fixed): a replan bounded by a battery is planned "
                     "again without its head starts",
}
_OPTIONAL = {"sensor_range_m": None, "finish": "free"}  # knobs the schema does not require: what absence means

def _pack(mask: np.ndarray) -> str:
    return base64.b64encode(np.packbits(np.asarray(mask, dtype=bool).ravel()).tobytes()).decode("ascii")


def _unpack(text: str, shape: tuple[int, int]) -> np.ndarray:
    bits = np.unpackbits(np.frombuffer(base64.b64decode(text), dtype=np.uint8))
    return bits[: shape[0] * shape[1]].astype(bool).reshape(shape)


def grid_record(area) -> dict:
    return {"name": area.name, "height": area.height, "width": area.width, "resolution_m": area.resolution,
            "origin_m": list(area.origin), "free_packbits_b64": _pack(area.free)}


def area_from_record(rec: dict):
    from mtusp import Area

    shape = (int(rec["height"]), int(rec["width"]))
    return Area(_unpack(rec["free_packbits_b64"], shape), float(rec["resolution_m"]),
                tuple(rec["origin_m"]), name=rec.get("name", "logged"))


def request_record(*, version: int, reason: str, outcome) -> dict:
    """The JSON of one planning request as the planner actually ran it (``outcome``: a ``PlanOutcome``)."""
    req, p = outcome.request, outcome.request.params
    return {"version": version, "reason": reason, "vehicle_ids": list(req.vehicle_ids),
            "starts_m": [list(map(float, s)) for s in outcome.snapped_starts_m],
            **{knob.key: knob.write(getattr(p, knob.field)) for knob in LOGGED_KNOBS},
            "iterations": int(outcome.iterations),
            "warm_start_version": req.warm_start_version if outcome.warm_started else None,
            "unseen_packbits_b64": None if req.unseen is None else _pack(req.unseen),
            "blocked_m": [list(map(float, d)) for d in req.blocked_m]}


def logged_knobs(rec: dict) -> dict[str, Any]:
    """The PlanParams fields a /plan/request record gives a replan (:data:`LOGGED_KNOBS`)."""
    def value(knob: LoggedKnob) -> Any:
        return knob.read(rec.get(knob.key, _OPTIONAL[knob.key]) if knob.key in _OPTIONAL else rec[knob.key])
    return {knob.field: value(knob) for knob in LOGGED_KNOBS if knob.read is not None}


@dataclass(frozen=True)
class Reproduction:
    """One logged plan planned again from its logged inputs."""

    version: int
    reason: str
    identical: bool
    logged_makespan: float
    replanned_makespan: float
    difference: str = ""


def reproduce(path, versions=None) -> list[Reproduction]:
    """Plan every logged request (or those in ``versions``) again and compare with the logged plan."""
    import mtusp
    from fleet.replan import blocked_area, run_planner
    from mission_io.mcaplog.reader import iter_records
    from mtusp.params import PlanParams
    from mtusp.vehicle import VehicleModel
    from mtusp.viewreplay import ViewReplay

    grid = None
    requests: dict[int, dict] = {}
    plans: dict[int, dict] = {}
    for rec in iter_records(path, [topics.MAP_GRID, topics.PLAN_REQUEST, topics.PLAN]):
        msg = rec.decoded()
        if rec.topic == topics.MAP_GRID:
            grid = msg
        elif rec.topic == topics.PLAN_REQUEST:
            requests[int(msg["version"])] = msg
        else:
            plans[int(msg["version"])] = msg
    if grid is None or not requests:
        raise LookupError(f"{path} holds no planning inputs ({topics.MAP_GRID}, {topics.PLAN_REQUEST}); "
                          "it was written before they were logged, or by `mtusp plan`")
    area = area_from_record(grid)
    wanted = sorted(requests) if versions is None else list(versions)
    out = []
    for v in wanted:
        if v not in requests or v not in plans:
            raise LookupError(f"plan version {v} is not in {path} (versions: {sorted(requests)})")
        req = requests[v]
        warm = None
        if req.get("warm_start_version") is not None:
            warm = mtusp.Plan.from_json(plans[int(req["warm_start_version"])]["plan"])
        unseen = None
        if req.get("unseen_packbits_b64"):
            unseen = _unpack(req["unseen_packbits_b64"], area.shape)
        planned_on = blocked_area(area, req.get("blocked_m") or ())
        if unseen is not None and planned_on is not area:
            unseen = unseen & planned_on.free
        params = PlanParams(**logged_knobs(req), time_limit_s=None, iterations=int(req["iterations"]),
                            vehicle=VehicleModel.from_json(plans[v]["plan"].get("vehicle")),
                            separation_m=plans[v]["plan"].get("separation_m"))
        res = run_planner(planned_on, params, vehicle_ids=req["vehicle_ids"], starts_m=req["starts_m"], unseen=unseen,
                          warm_start=warm, replay=ViewReplay.from_stats(plans[v]["plan"].get("stats") or {}))
        got = mtusp.Plan.from_json(res.plan.to_json()).to_json()  # in the form the log holds (as read back)
        logged = plans[v]["plan"]
        diff = ""
        if got["vehicles"] != logged["vehicles"]:
            for a, b in zip(got["vehicles"], logged["vehicles"]):
                if a != b:
                    diff = (f"{a['id']}: {len(a['waypoints'])} waypoints planned again, "
                            f"{len(b['waypoints'])} logged")
                    break
            diff = diff or "different vehicles"
        out.append(Reproduction(v, plans[v].get("reason", ""), not diff, float(logged["objective"]["makespan"]),
                                float(got["objective"]["makespan"]), diff))
    return out
