"""mtusp.variants: the plan document's variants as StrEnums; an unknown value is one clear error."""

import json

import pytest

from mtusp.errors import PlanInputError
from mtusp.variants import CoverKind, Finish, Method, Steering, choices, parse
from mtusp.vehicle import VehicleModel


def test_members_equal_their_old_strings_and_write_them():
    assert Steering.CAR == "car" and Method("views") is Method.VIEWS and f"{Finish.START}" == "start"
    assert json.dumps({"steering": Steering.SKID}) == '{"steering": "skid"}'
    assert choices(CoverKind) == ("maximal", "disjoint") and choices(Method) == ("views", "tabu", "paper")


def test_an_unknown_value_is_refused_where_it_enters():
    assert parse(Steering, "car", "steering") is Steering.CAR
    with pytest.raises(PlanInputError, match=r"unknown steering 'tank'; choose from skid, car"):
        parse(Steering, "tank", "steering")
    with pytest.raises(PlanInputError, match="unknown steering 'tank'"):
        VehicleModel(steering="tank")
    assert VehicleModel(steering="car", turn_radius_m=1.0).steering is Steering.CAR
    assert VehicleModel.from_json({"steering": "car", "turn_radius_m": 1.0}).to_json()["steering"] == "car"


def test_finish_is_refused_by_parse_in_its_own_words():
    assert parse(Finish, "start", "finish") is Finish.START
    with pytest.raises(PlanInputError, match=r"^finish 'home' must be 'free' or 'start'$"):
        parse(Finish, "home", "finish")
