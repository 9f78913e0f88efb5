"""fleet.livewire: the JSON the web page reads: the map's bits and the seen owners decode back to the
grids, metres round to the centimetre, a delta carries routes only when the plan changed, and the
wire refuses NaN."""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest

from fleet.liverecords import UNSEEN, LiveDelta, LiveSnapshot, LogLine, MapView, RoverState, RoverView
from fleet.livewire import delta_json, encode, rover_json, snapshot_json


def _rover(vehicle: str, index: int, **kw) -> RoverView:
    fields = dict(vehicle=vehicle, index=index, state=RoverState.HELD, x_m=1.23456, y_m=-0.004, heading_deg=271.26,
                  yaw_deg=None, mode="AUTO", armed=True, battery_pct=55.0, battery_v=None, reached=0, waypoints=3,
                  plan_version=2, radius_m=0.3, track=((0.111, 0.119), (1.0, 2.005)), route=((3.0, 4.0),),
                  detail="ugv2")
    return RoverView(**{**fields, **kw})


def _snapshot() -> LiveSnapshot:
    free = np.array([[1, 1, 0], [0, 1, 1]], dtype=bool)
    seen = np.array([[0, UNSEEN, UNSEEN], [UNSEEN, 1, 1]])
    rovers = (_rover("ugv1", 0), _rover("ugv2", 1, state=RoverState.DRIVING, x_m=None, y_m=None, detail=""))
    return LiveSnapshot(seq=7, map=MapView(free, 0.5, (10.0, 20.0), "room"), vehicles=("ugv1", "ugv2"),
                        rovers=rovers, seen_by=seen, routes=(("ugv1", ((0.0, 0.0), (3.004, 4.0))),),
                        plan_version=2, plan_reason="replan", coverage=0.123456,
                        log=(LogLine(5, "event", "ugv1 held for ugv2"),), outcome=None)


def test_the_snapshot_decodes_back_to_the_grids():
    s = _snapshot()
    j = json.loads(encode(snapshot_json(s)))
    assert j["type"] == "snapshot" and j["seq"] == 7 and j["vehicles"] == ["ugv1", "ugv2"]
    m = j["map"]
    assert (m["width"], m["height"], m["resolution_m"], m["origin_m"], m["name"]) == (3, 2, 0.5, [10.0, 20.0], "room")
    bits = np.unpackbits(np.frombuffer(base64.b64decode(m["free"]), np.uint8))[:6].reshape(2, 3)
    assert (bits.astype(bool) == s.map.free).all()   # row-major, row 0 the northern row
    seen = np.frombuffer(base64.b64decode(j["seen"]), np.uint8).reshape(2, 3)
    assert seen.tolist() == [[1, 0, 0], [0, 2, 2]]   # 0 unseen, else the owner's index + 1
    assert j["routes"] == {"ugv1": [[0.0, 0.0], [3.0, 4.0]]}
    assert j["tracks"] == {"ugv1": [[0.11, 0.12], [1.0, 2.0]], "ugv2": [[0.11, 0.12], [1.0, 2.0]]}
    assert j["coverage"] == 0.1235 and j["plan_version"] == 2 and j["plan_reason"] == "replan"
    assert j["log"] == [{"time_ns": 5, "kind": "event", "text": "ugv1 held for ugv2"}] and j["outcome"] is None


def test_a_rover_is_rounded_and_carries_no_track_or_route():
    r = rover_json(_rover("ugv1", 0))
    assert set(r) == {"vehicle", "index", "state", "x_m", "y_m", "heading_deg", "mode", "armed", "yaw_deg",
                      "battery_pct", "battery_v", "reached", "waypoints", "progress", "plan_version", "radius_m",
                      "detail"}
    assert (r["state"], r["x_m"], r["y_m"], r["heading_deg"], r["yaw_deg"]) == ("held", 1.23, -0.0, 271.3, None)
    assert r["progress"] == 0.3333 and r["battery_v"] is None and r["detail"] == "ugv2"
    unplaced = rover_json(_rover("ugv2", 1, x_m=None, y_m=None, heading_deg=None))
    assert unplaced["x_m"] is None and unplaced["y_m"] is None and unplaced["heading_deg"] is None


def _delta(plan_changed: bool, routes=()) -> LiveDelta:
    return LiveDelta(seq=8, vehicles=("ugv1", "ugv2"), rovers=(_rover("ugv1", 0),),
                     seen_cells=np.array([[2, 0], [5, 1]]), tracks_added=(("ugv1", 2, ((1.004, 2.0),)),),
                     plan_version=3, plan_reason="lost", plan_changed=plan_changed, routes=routes,
                     coverage=None, log=(), outcome="complete", reset=False)


def test_a_delta_has_the_new_cells_flat_and_routes_only_when_the_plan_changed():
    j = json.loads(encode(delta_json(_delta(False))))
    assert j["type"] == "delta" and j["seq"] == 8 and [r["vehicle"] for r in j["rovers"]] == ["ugv1"]
    assert j["seen"] == [2, 0, 5, 1] and j["tracks"] == {"ugv1": {"from": 2, "points": [[1.0, 2.0]]}}
    assert j["routes"] is None and j["coverage"] is None and j["outcome"] == "complete" and j["reset"] is False
    changed = delta_json(_delta(True, (("ugv2", ((1.0, 1.0),)),)))
    assert changed["routes"] == {"ugv2": [[1.0, 1.0]]}


def test_the_wire_is_compact_and_refuses_nan():
    assert encode({"a": [1, 2], "b": None}) == b'{"a":[1,2],"b":null}'
    with pytest.raises(ValueError):
        encode({"x": math.nan})
    with pytest.raises(ValueError):   # a rover at a NaN position is not sent as invalid JSON
        encode(rover_json(_rover("ugv1", 0, x_m=math.nan)))
