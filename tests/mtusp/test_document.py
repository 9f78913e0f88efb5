"""The plan document: JSON round trip, the schema file, named errors on bad files, old files. The file
``mtusp plan`` writes: tests/app/test_document.py."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mtusp
from mtusp.document import (VEHICLE_ID_PATTERN, Plan, PlanDocumentError, PlanStats, VehicleIdError, VehiclePlan,
                            Verification, check_vehicle_id, is_vehicle_id, plan_schema)
from mtusp.vehicle import VehicleModel

DATA = Path(__file__).resolve().parents[1] / "data"
SCHEMA_FILE = Path(mtusp.__file__).resolve().parent / "schemas" / "plan.schema.json"
VALIDATOR = jsonschema.Draft7Validator(plan_schema())


def _small() -> dict:
    return json.loads((DATA / "mission_plan_small.json").read_text())


# -- round trip ------------------------------------------------------------------------------------

_coord = st.integers(-10**8, 10**8).map(lambda i: i / 1e6)  # what to_json's 6-decimal rounding keeps
_ids = st.from_regex(r"\A[A-Za-z0-9_\-]{1,8}\Z")


@st.composite
def _vehicle(draw, vid: str) -> VehiclePlan:
    n = draw(st.integers(1, 6))
    wps = draw(st.lists(st.tuples(_coord, _coord), min_size=n, max_size=n))
    surv = draw(st.lists(st.integers(0, n - 1), max_size=n))
    return VehiclePlan(id=vid, waypoints=np.array(wps, dtype=float), surveillance=tuple(surv))


@st.composite
def _plans(draw) -> Plan:
    ids = draw(st.lists(_ids, min_size=1, max_size=4, unique=True))
    vehicles = tuple(draw(_vehicle(v)) for v in ids)
    stats = draw(st.none() | st.builds(
        PlanStats, sets=st.integers(0, 500), elapsed_s=st.floats(0, 100), iterations=st.integers(0, 10**6),
        seed=st.integers(-5, 2**31), method=st.none() | st.sampled_from(["tabu", "paper"]),
        grid=st.none() | st.tuples(st.integers(0, 99), st.integers(0, 99)),
        resolution_m=st.none() | st.floats(0.01, 5), extra=st.dictionaries(st.sampled_from(["version", "note"]),
                                                                           st.integers(0, 9))))
    verification = draw(st.none() | st.builds(
        Verification, ok=st.booleans(), coverage=st.floats(0, 1), target_cells=st.integers(0, 100),
        covered_cells=st.integers(0, 100),
        blocked_segments=st.lists(st.tuples(st.sampled_from(ids), st.integers(0, 9)), max_size=2).map(tuple)))
    vehicle = draw(st.sampled_from([VehicleModel(), VehicleModel(steering="car", turn_radius_m=2.5, speed_m_s=0.8,
                                                                 robot_radius_m=0.3, clearance_m=0.2)]))
    return Plan(vehicles=vehicles, sensor_range_m=draw(st.just(math.inf) | st.floats(0.1, 1e4)),
                alpha=draw(st.floats(0, 1)), stats=stats, verification=verification, vehicle=vehicle,
                extra=draw(st.dictionaries(st.sampled_from(["comment", "map"]), st.text(max_size=5))))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_plans())
def test_document_to_json_to_document_is_the_same_and_valid_against_the_schema(plan):
    text = json.dumps(plan.to_json(), allow_nan=False)
    data = json.loads(text)
    VALIDATOR.validate(data)
    back = Plan.from_json(data)
    assert back == plan
    assert back.to_json() == data


def test_python_names_carry_units_and_json_keys_do_not_change():
    plan = Plan.from_json(_small())
    assert plan.sensor_range_m == 20.0 and plan.makespan_m == 300.0 and plan.total_m == 400.0
    assert plan.objective.makespan_m == 300.0 and plan.stats.elapsed_s == 0.0
    data = plan.to_json()
    assert list(data) == ["vehicles", "sensor_range", "alpha", "objective", "stats", "vehicle"]
    assert data["objective"] == {"makespan": 300.0, "total": 400.0}
    assert data["stats"] == {"sets": 4, "seconds": 0.0, "iterations": 0, "seed": 1}


# -- the planner's plans validate against the schema file ------------------------------------------

def _centre(area, r, c):
    x, y = area.cell_center(r, c)
    return float(x), float(y)


@pytest.mark.parametrize("sensor_range, method", [(6.0, "tabu"), (math.inf, "tabu"), (5.0, "paper")])
def test_every_plan_the_planner_writes_validates_against_the_schema_file(sensor_range, method):
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    result = mtusp.plan(area, [_centre(area, 31, 0), _centre(area, 0, 31)], sensor_range, iterations=15,
                        time_limit_s=None, seed=3, method=method)
    data = json.loads(json.dumps(result.plan.to_json(), allow_nan=False))
    schema = json.loads(SCHEMA_FILE.read_text())  # the file itself, as an outside tool reads it
    jsonschema.Draft7Validator.check_schema(schema)
    jsonschema.Draft7Validator(schema).validate(data)
    assert set(data) == {"vehicles", "sensor_range", "alpha", "objective", "stats", "verification", "vehicle"}
    assert data["verification"] == result.report.to_json()  # the plan carries its own check
    assert Plan.from_json(data) == result.plan
    assert (data["sensor_range"] is None) == math.isinf(sensor_range)


def test_a_car_plan_with_backward_legs_validates_and_reads_back():
    data = _small()
    data["vehicles"][0]["reverse"] = [2, 3]
    data["vehicle"] = {**VehicleModel(steering="car", turn_radius_m=1.0, can_reverse=True).to_json()}
    jsonschema.Draft7Validator(json.loads(SCHEMA_FILE.read_text())).validate(data)
    plan = Plan.from_json(data)
    assert plan.vehicles[0].reverse == (2, 3) and plan.vehicles[1].reverse == ()
    assert plan.to_json()["vehicles"][0]["reverse"] == [2, 3] and "reverse" not in plan.to_json()["vehicles"][1]
    forward = VehicleModel(steering="car", turn_radius_m=1.0, can_reverse=False)
    assert VehicleModel.from_json(forward.to_json()) == forward and forward.to_json()["can_reverse"] is False


def test_the_log_schema_of_plan_is_the_schema_file():
    from mission_io.mcaplog import schemas

    assert schemas.PLAN["properties"]["plan"] == json.loads(SCHEMA_FILE.read_text())


# -- bad files: one error naming the field ---------------------------------------------------------

def _with(path: str, value=None, delete: bool = False):
    """The small plan with the field at ``path`` (dotted, [i] for list items) set or deleted."""
    def make():
        data = _small()
        parts = path.replace("[", ".[").split(".")
        node = data
        for p in parts[:-1]:
            node = node[int(p[1:-1])] if p.startswith("[") else node[p]
        last = parts[-1]
        key = int(last[1:-1]) if last.startswith("[") else last
        if delete:
            del node[key]
        else:
            node[key] = value
        return data
    return make


# (the file, the path the error must name, whether the schema can see it too)
BAD = [
    (lambda: [], "", True),
    (_with("vehicles", delete=True), "vehicles", True),
    (_with("vehicles", []), "vehicles", True),
    (_with("sensor_range", delete=True), "sensor_range", True),
    (_with("sensor_range", 0), "sensor_range", True),
    (_with("sensor_range", "10"), "sensor_range", True),
    (_with("alpha", 1.5), "alpha", True),
    (_with("vehicles[1].id", "ugv 2"), r"vehicles\[1\]\.id", True),
    (_with("vehicles[1].id", "ugv1"), r"vehicles\[1\]\.id", False),
    (_with("vehicles[0].waypoints", []), r"vehicles\[0\]\.waypoints", True),
    (_with("vehicles[0].waypoints[2]", [1.0, "x"]), r"vehicles\[0\]\.waypoints\[2\]", True),
    (_with("vehicles[0].waypoints[2]", [1.0]), r"vehicles\[0\]\.waypoints\[2\]", True),
    (_with("vehicles[1].surveillance[1]", 3), r"vehicles\[1\]\.surveillance\[1\]", False),
    (_with("vehicles[1].surveillance", 2), r"vehicles\[1\]\.surveillance", True),
    (_with("vehicles[0].surveilance", [1]), r"vehicles\[0\]\.surveilance", True),
    (_with("vehicles[0].reverse", [0]), r"vehicles\[0\]\.reverse\[0\]", True),
    (_with("vehicles[0].reverse", [2, 1]), r"vehicles\[0\]\.reverse\[1\]", False),
    (_with("vehicles[0].reverse", 2), r"vehicles\[0\]\.reverse", True),
    (_with("objective.makespan", 250.0), r"objective\.makespan", False),
    (_with("objective.span", 1.0), r"objective\.span", True),
    (_with("stats.seed", delete=True), r"stats\.seed", True),
    (_with("stats.iterations", -1), r"stats\.iterations", True),
    (_with("stats.grid", [3]), r"stats\.grid", True),
    (_with("verification", {"ok": "yes", "coverage": 1.0, "target_cells": 1, "covered_cells": 1}),
     r"verification\.ok", True),
    (_with("vehicle", {"steering": "tank"}), "vehicle", True),
    (_with("vehicle", {"steering": "car"}), "vehicle", True),
    (_with("vehicle", {"speed_m_s": 1.0, "top_speed": 2.0}), "vehicle", True),
    (_with("format", 2), "format", True),
]


@pytest.mark.parametrize("make, path, schema_sees", BAD)
def test_a_bad_file_raises_one_error_naming_the_field(make, path, schema_sees):
    data = make()
    where = f" field {path}" if path else ""
    with pytest.raises(PlanDocumentError, match=rf"^plan JSON{where}: ") as info:
        Plan.from_json(copy.deepcopy(data))
    assert "docs/plan-format.md" in str(info.value)
    assert isinstance(info.value, ValueError)  # the CLI turns it into one line
    if schema_sees:
        assert not VALIDATOR.is_valid(data)


def test_the_small_test_file_is_valid_for_both_the_reader_and_the_schema():
    VALIDATOR.validate(_small())
    Plan.from_json(_small())


# -- compatibility ---------------------------------------------------------------------------------

def test_an_old_file_without_vehicle_block_reads_as_the_default_vehicle():
    data = _small()
    assert "vehicle" not in data
    plan = Plan.from_json(data)
    assert plan.vehicle == VehicleModel()
    assert plan.vehicle.steering == "skid" and plan.to_json()["vehicle"] == VehicleModel().to_json()


def test_an_old_file_with_partial_stats_and_empty_objective_reads():
    data = _small()
    data["objective"] = {}  # what a fleet assignment's one-vehicle plan used to carry
    data["stats"] = {"sets": 1, "seconds": 0.5, "iterations": 3, "seed": 0, "version": 4}
    plan = Plan.from_json(data)
    assert plan.stats.method is None and dict(plan.stats.extra) == {"version": 4}
    assert plan.to_json()["stats"] == data["stats"]


def test_unknown_top_level_keys_are_kept_and_written_back():
    data = {**_small(), "comment": "surveyed twice", "site": {"name": "yard"}}
    plan = Plan.from_json(data)
    assert dict(plan.extra) == {"comment": "surveyed twice", "site": {"name": "yard"}}
    out = plan.to_json()
    assert out["comment"] == "surveyed twice" and out["site"] == {"name": "yard"}
    VALIDATOR.validate(out)
    assert Plan.from_json({**_small(), "format": 1}).extra == {}  # format 1 is this format


def test_documents_are_checked_when_built_not_only_when_read():
    v = VehiclePlan(id="ugv1", waypoints=[[0, 0], [3, 4]], surveillance=(1,))
    assert v.length_m == 5.0 and not v.waypoints.flags.writeable
    with pytest.raises(PlanDocumentError, match="vehicles\\[1\\].id"):
        Plan(vehicles=(v, v), sensor_range_m=3.0, alpha=1.0)
    with pytest.raises(PlanDocumentError, match="surveillance\\[0\\]"):
        VehiclePlan(id="ugv1", waypoints=[[0, 0]], surveillance=(1,))
    with pytest.raises(PlanDocumentError, match="sensor_range"):
        Plan(vehicles=(v,), sensor_range_m=float("nan"), alpha=1.0)
    with pytest.raises(TypeError):
        Plan((v,), 3.0, 1.0)  # keyword-only
    plan = Plan(vehicles=(v,), sensor_range_m=math.inf, alpha=0.5)
    assert plan.vehicle_plan("ugv1") is v
    with pytest.raises(LookupError, match="ugv2"):
        plan.vehicle_plan("ugv2")


# -- the vehicle-id rule: one copy ------------------------------------------------------------------

@pytest.mark.parametrize("vid, ok", [("ugv1", True), ("UGV_2-b", True), ("", False), ("a/b", False),
                                     ("a b", False), ("ugv1\n", False), ("*", False), (3, False)])
def test_one_vehicle_id_rule_for_plan_keys_and_topics(vid, ok):
    from fleet import keys
    from mission_io.mcaplog import LogError, schemas

    assert is_vehicle_id(vid) is ok
    if vid != "ugv1\n":  # Python's re, which jsonschema uses, lets "$" match before a final newline
        assert VALIDATOR.is_valid({"vehicles": [{"id": vid, "waypoints": [[0, 0]]}], "sensor_range": None,
                                   "alpha": 1}) is ok
    if ok:
        assert check_vehicle_id(vid) == keys.check_vehicle_id(vid) == schemas.check_vehicle(vid) == vid
    else:
        for check, error in ((check_vehicle_id, VehicleIdError), (keys.check_vehicle_id, ValueError),
                             (schemas.check_vehicle, LogError)):
            with pytest.raises(error, match="vehicle id"):
                check(vid)
    assert plan_schema()["properties"]["vehicles"]["items"]["properties"]["id"]["pattern"] == VEHICLE_ID_PATTERN


def test_the_example_in_docs_plan_format_reads_and_validates():
    text = (Path(__file__).resolve().parents[2] / "docs" / "plan-format.md").read_text()
    example = text.split("```json", 1)[1].split("```", 1)[0]
    data = json.loads(example)
    VALIDATOR.validate(data)
    plan = Plan.from_json(data)
    assert plan.to_json() == data
