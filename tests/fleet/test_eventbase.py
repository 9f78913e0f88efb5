"""fleet.eventbase: the base record of the coordinator's events."""

from __future__ import annotations

import json
from dataclasses import FrozenInstanceError, dataclass
from typing import ClassVar

import pytest

from fleet.errors import RecordError
from fleet.eventbase import FleetEvent
from fleet.variants import Cause


@dataclass(frozen=True, kw_only=True)
class _Sample(FleetEvent):
    kind: ClassVar[str] = "sample"
    variants: ClassVar[dict[str, type]] = {"cause": Cause}
    vehicles: tuple[str, ...] = ()
    cause: Cause = Cause.SILENCE


def test_a_variant_field_takes_its_member_from_a_string():
    ev = _Sample(vehicles=("ugv1",), cause="silence", time_ns=5)
    assert ev.cause is Cause.SILENCE


def test_an_unknown_variant_is_refused_where_it_enters():
    with pytest.raises(RecordError, match="'eaten by a grue' not understood"):
        _Sample(cause="eaten by a grue")


def test_the_json_is_kind_time_then_the_fields_with_lists_for_tuples():
    ev = _Sample(vehicles=("ugv1", "ugv2"), time_ns=7)
    assert ev.payload() == {"vehicles": ["ugv1", "ugv2"], "cause": "silence"}
    assert list(json.loads(ev.to_json())) == ["kind", "time_ns", "vehicles", "cause"]
    assert json.loads(ev.to_json())["kind"] == "sample" and ev.to_dict()["time_ns"] == 7


def test_events_are_frozen_and_timed_by_default():
    ev = _Sample()
    assert ev.time_ns > 0
    with pytest.raises(FrozenInstanceError):
        ev.time_ns = 1
