"""mtusp.planfields: each field check names the bad field, the vehicle-id rule, the JSON readers."""

import math

import numpy as np
import pytest

from mtusp.errors import PlanInputError
from mtusp.planfields import (PlanDocumentError, VehicleIdError, at, check_plan_vehicle_id, check_vehicle_id,
                              frozen_extra, integer, is_int, is_number, join_path, json_object, number,
                              refuse_unknown, require, string)


def test_paths_join_with_dots_and_indexes():
    assert join_path("vehicles[1]", "waypoints[3]") == "vehicles[1].waypoints[3]"
    assert join_path("vehicles", "[1]") == "vehicles[1]"
    assert join_path("", "alpha") == "alpha" and join_path("stats", "") == "stats"


def test_an_error_inside_at_names_its_field_below_the_prefix():
    with pytest.raises(PlanDocumentError) as exc:
        with at("vehicles[2]"):
            raise PlanDocumentError("waypoints[0]", "is not finite")
    assert exc.value.path == "vehicles[2].waypoints[0]" and exc.value.problem == "is not finite"
    with pytest.raises(PlanDocumentError) as exc:
        with at("vehicle"):
            raise PlanInputError("speed_m_s must be > 0")
    assert exc.value.path == "vehicle" and "speed_m_s" in str(exc.value)


def test_numbers_integers_and_strings_are_read_or_refused():
    assert number(2, "x") == 2.0 and isinstance(number(2, "x"), float)
    for bad in (True, math.nan, math.inf, "1", None):
        with pytest.raises(PlanDocumentError, match="not a finite number"):
            number(bad, "x")
    with pytest.raises(PlanDocumentError, match="must be > 0"):
        number(0.0, "x", positive=True)
    with pytest.raises(PlanDocumentError, match=">= 1"):
        number(0.5, "x", minimum=1.0)
    assert integer(np.int64(3), "n") == 3 and is_int(np.int32(1)) and not is_int(True) and not is_int(1.0)
    with pytest.raises(PlanDocumentError, match=">= 0"):
        integer(-1, "n", minimum=0)
    assert is_number(1.5) and not is_number(False)
    assert string("a", "s") == "a"
    with pytest.raises(PlanDocumentError, match="not a string") as exc:
        string(3, "stats.method")
    assert exc.value.path == "stats.method"


def test_objects_required_and_unknown_keys():
    assert json_object({"a": 1}, "") == {"a": 1}
    with pytest.raises(PlanDocumentError, match="must be an object, not list"):
        json_object([], "stats")
    with pytest.raises(PlanDocumentError) as exc:
        require({"a": 1}, ("a", "b"), "objective")
    assert exc.value.path == "objective.b" and exc.value.problem == "is missing"
    with pytest.raises(PlanDocumentError) as exc:
        refuse_unknown({"id": 1, "survey": 2}, ("id", "surveillance"), "")
    assert exc.value.path == "survey" and "known: id, surveillance" in exc.value.problem


def test_the_vehicle_id_rule_and_its_error_types():
    assert check_vehicle_id("r-1_a") == "r-1_a"
    with pytest.raises(VehicleIdError, match="letters, digits"):
        check_vehicle_id("r/1")
    with pytest.raises(KeyError):
        check_vehicle_id("", KeyError)
    with pytest.raises(PlanDocumentError) as exc:
        check_plan_vehicle_id(7)
    assert exc.value.path == "id"


def test_extras_are_frozen_deep_copies():
    inner = {"k": [1]}
    out = frozen_extra({"note": inner})
    inner["k"].append(2)
    assert out["note"] == {"k": [1]}
    with pytest.raises(TypeError):
        out["x"] = 1  # type: ignore[index]
    assert frozen_extra({}) == {}
