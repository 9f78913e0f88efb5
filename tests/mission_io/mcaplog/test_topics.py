"""The log's topic names, built and read back in one place."""

import pytest

from mission_io.mcaplog import LogError, schemas, topics


def test_per_vehicle_topics_round_trip():
    for build, kind in ((topics.status, topics.STATUS), (topics.fix, topics.FIX), (topics.mavlink, topics.MAVLINK)):
        t = build("ugv-1_a")
        assert topics.parse(t) == topics.VehicleTopic(kind, "ugv-1_a")
        assert topics.vehicle_of(t) == "ugv-1_a"
    assert topics.status("ugv1") == "/fleet/ugv1/status" and topics.mavlink("ugv1") == "/mavlink/ugv1"


def test_other_topics_have_no_vehicle():
    for t in (topics.PLAN, topics.EVENTS, topics.MAP, topics.MAP_GRID, topics.PLAN_REQUEST, topics.COVER,
              "/fleet/a/b/status", "/mavlink/", "/fleet//status", "/fleet/a/other"):
        assert topics.parse(t) is None and topics.vehicle_of(t) is None, t


def test_vehicle_ids_that_cannot_be_a_topic_chunk_are_refused():
    for bad in ("a/b", "*", "", "x y", None):
        assert not topics.is_vehicle_id(bad)
        with pytest.raises(LogError, match="vehicle id"):
            topics.status(bad)


def test_the_schemas_module_uses_the_registry():
    assert schemas.TOPIC_PLAN == topics.PLAN and schemas.TOPIC_EVENTS == topics.EVENTS
    assert schemas.status_topic is topics.status and schemas.vehicle_of_topic is topics.vehicle_of


def test_a_topic_kind_is_a_member_that_equals_its_old_string():
    parsed = topics.parse("/mavlink/ugv2")
    assert parsed.kind is topics.TopicKind.MAVLINK and parsed.kind == "mavlink"
    assert topics.TopicKind("status") is topics.STATUS
